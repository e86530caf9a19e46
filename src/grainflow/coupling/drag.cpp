#include "grainflow/coupling/drag.hpp"

#include <sstream>

#include "grainflow/core/error.hpp"

namespace grainflow::coupling {

std::string ValidityRange::explain(std::string_view law, double re, double eps) const {
  if (contains(re, eps)) return {};
  std::ostringstream s;
  s << "drag law " << law << " used outside its validity: ";
  if (eps < eps_min || eps > eps_max)
    s << "porosity " << eps << " not in [" << eps_min << ", " << eps_max << "]";
  else
    s << "Reynolds number " << re << " not in [" << re_min << ", " << re_max << "]";
  return s.str();
}

std::string_view drag_law_name(DragLaw law) {
  return visit_drag_law(law, [](auto l) { return decltype(l)::name; });
}

DragLaw drag_law_from_name(std::string_view name, const std::string& where) {
  std::string known;
  for (DragLaw law : all_drag_laws) {
    if (drag_law_name(law) == name) return law;
    known += (known.empty() ? "" : ", ") + std::string(drag_law_name(law));
  }
  throw Error("unknown drag law '" + std::string(name) + "'", where, "known drag laws: " + known);
}

double exchange_coefficient(DragLaw law, double d, double eps, double w, double rho, double mu) {
  return visit_drag_law(law, [&](auto l) { return decltype(l)::beta(d, eps, w, rho, mu); });
}

double drag_reynolds(DragLaw law, double d, double eps, double w, double rho, double mu) {
  return visit_drag_law(law, [&](auto l) { return decltype(l)::reynolds(d, eps, w, rho, mu); });
}

double drag_slip_exponent(DragLaw law, double d, double eps, double w, double rho, double mu) {
  return visit_drag_law(law, [&](auto l) { return slip_exponent<decltype(l)>(d, eps, w, rho, mu); });
}

ValidityRange drag_validity(DragLaw law) {
  return visit_drag_law(law, [](auto l) { return decltype(l)::validity; });
}

}  // namespace grainflow::coupling
