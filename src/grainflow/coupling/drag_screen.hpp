#pragma once
// drag_linearisation = automatic's Reynolds screen (drag_linearisation.cpp, choose_drag_linearisation; docs/coupling.md
// "auto"; review RH3, session 23): per drag law, a Reynolds number Re_half (the law's own, Law::reynolds) at or below
// which its slip exponent k = d ln beta / d ln s (slip_exponent) is at most 1/2 for every eps in [0.01, 1]; 0 where no
// such bound holds. A free body whose implicit factor a is at most 2 and whose grains are all at or below Re_half
// (and at eps >= 0.01) has ring <= a / 2 <= 1: its Picard step cannot ring, and k is not evaluated. The first Re
// with k > 1/2 over eps in [0.01, 1] (step 0.001) and Re on a grid of 1000 points a decade (2026-12-15): Schiller-
// Naumann 66.4, Wen-Yu 66.2, Di Felice 35.3, Rong 43.4, Gidaspow 17.2 (its Ergun branch at eps -> 0.8: 85.7 (1 -
// eps)), Beetstra 7.57; Ergun none (its k -> 1 as eps -> 1 at any Re); the values below keep a margin of 10-15 %
// (AutoDrag.SlipExponentIsAtMostAHalfBelowTheScreensReynoldsNumber).
#include "grainflow/coupling/drag.hpp"

namespace grainflow::coupling {

constexpr double auto_screen_min_eps = 0.01;  // below it the table is not checked: every such grain gets its k

constexpr double half_slip_exponent_reynolds(DragLaw law) {
  switch (law) {
    case DragLaw::schiller_naumann:
    case DragLaw::wen_yu:
      return 60.0;
    case DragLaw::di_felice:
      return 30.0;
    case DragLaw::rong:
      return 38.0;
    case DragLaw::gidaspow:
      return 15.0;
    case DragLaw::beetstra:
      return 6.5;
    case DragLaw::ergun:
      return 0.0;
  }
  return 0.0;
}

}  // namespace grainflow::coupling
