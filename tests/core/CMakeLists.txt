gf_add_test(core_tests SOURCES test_atomic_file.cpp test_log.cpp test_types.cpp LIBS grainflow::core)
