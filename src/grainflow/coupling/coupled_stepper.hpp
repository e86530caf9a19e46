#pragma once
// CoupledStepper<dim>: one staggered FEM-DEM time step (DESIGN.md "One coupled time step", issue 4
// "Forces" and "Time stepping"). Grains are the particles of a grains::GrainSystem (a single grain is
// a body with one particle; a cluster's particles each see the fluid and their forces are summed on
// the body, with the torque of their offsets).
//
// step(dt), from the state (x^n, v^n) of the grains and (u^n, p^n) of the fluid:
//  (a) porosity eps = 1 - phi and solid flux phi v on the nodes from the grains' current positions
//      (PCM by default, OCM as an option); phi is clamped to max_solid_fraction (counted). They go to
//      the fluid as set_porosity and set_solid_flux, i.e. continuity div(eps u) + div(phi v) = 0 (the
//      fluid's own option Parameters::solid_flux_from_porosity_change replaces phi v by
//      (eps - eps_old)/dt inside the solver; the stepper sets phi v either way).
//  (b) per grain g: u^n and eps interpolated at its centre with the P1 weights of the element holding
//      it (PointLocator, hinted by the last element), w = |u - v|, beta_g = law.beta(d, eps, w, rho, mu)
//      [kg/s] (frozen over the step: Picard-lagged in w; "Drag linearisation" below for newton). In 2D a grain
//      is a disk of unit depth and the law (written for a sphere of the same diameter) is applied per unit grain
//      VOLUME: beta_g = beta_p (pi d^2/4) / (pi d^3/6) = 1.5 beta_p / d [kg/(s m)], so that the mixture-level closures
//      (Ergun's pressure drop, hindered settling, a fluidised bed's weight) hold in 2D with area
//      fractions, and a lone disk settles at the sphere's terminal velocity. (The sphere's beta_p
//      applied to a disk would make the 2D drag per unit volume 2d/3 times the 3D one.) The drag enters the fluid
//      IMPLICITLY as the nodal volume coefficient gamma_i = sum_g beta_g lambda_i(x_g) / V_i [kg/(m^3 s)] and the
//      beta-weighted solid velocity v_d,i = sum_g beta_g v_g lambda_i(x_g) / (V_i gamma_i) with the same
//      weights, assembled LUMPED (fluid::Solver::DragAssembly::lumped, the vertex rule): node i gets
//      V_i gamma_i (v_d,i - u_i^{n+1}) = sum_g beta_g lambda_i(x_g) (v_g - u_i^{n+1}), whose sum over
//      the nodes is -sum_g beta_g (u^{n+1}(x_g) - v_g) for ANY u: the fluid receives exactly the drag
//      the grains get in (d), sum_g F_d,g (tests/coupling/test_momentum.cpp). (Assembled as
//      int gamma_h (v_d,h - u_h) N with gamma and v_d interpolated separately, v_d = 0 on the ring of
//      nodes around a lone grain's element pulled them towards rest, and the fluid received 50-78% of
//      the drag: fixed 2026-12-13.) The grain side's backward Euler (d) adds -beta (v^{n+1} - v^n),
//      which the fluid (given v^n) does not see: a gap that telescopes over the steps (docs/coupling.md),
//      unless CoupledParameters::exact_momentum gives it to the fluid after the grain step ("Exact
//      momentum" below). Stiff drag does not limit dt on the fluid side.
//  (c) fluid step(dt) -> (u^{n+1}, p^{n+1}).
//  (d) per grain: F_p = -V_g grad p^{n+1} (P1 gradient in its element; model A: buoyancy comes through
//      grad p, not added separately) and F_d = beta_g (u^{n+1}(x_g) - v_g^n).
//      Semi-implicit on the grain side. GrainSystem has no implicit-force hook (bodies.force is held
//      constant over the sub-steps), so the held force is chosen so that, without contacts, the step
//      is exactly backward Euler in the drag over dt:
//        v^{n+1} = v^n + dt/m (m g + F_p + beta (u^{n+1} - v^{n+1}))
//      <=>  m g + held = (m g + F_p + F_d) / (1 + a),  a = beta dt / m  (a = dt inv_m sum beta for a
//      cluster), i.e. held = (F_p + F_d - a m g) / (1 + a). A free cluster's rotation (session 28) is its own
//      backward Euler: its generalised mass M + theta dt K, K = sum_q beta_q J_q^T J_q (rotation B and the cross
//      term to its translation), solved exactly by the grain side (hold_forces; GrainSystem::implicit_cluster),
//      its torque r x F held unscaled; a single grain's (resolved) torque is divided by 1 + theta (a + a_rot) as
//      before. It is unconditionally stable and monotone in the drag (the slip error is divided by
//      1 + a per step), and it keeps the fixed point: at terminal velocity m g + F_p + F_d = 0 whatever
//      a. With contacts the NSCD sub-steps must see the same implicit drag, or a body at rest on a
//      floor would put only 1/(1 + a) of its weight on it: the stepper sets
//      GrainSystem::implicit_drag_factor = theta a, and the contact impulses R move the body with the
//      inverse mass 1/(m (1 + theta a)), so that m (1 + theta a)(v^{n+1} - v^n) = dt (m g + F) + sum R:
//      backward Euler (trapezoidal for theta = 1/2) in the drag with the contacts included
//      (tests/coupling/test_resting_contact.cpp). For a ≪ 1 it is the explicit drag.
//      CoupledReport::max_implicit_factor reports the largest a (a > 1: drag stiffer than one step).
//      With implicit_grain_drag = false the drag is explicit (held = F_p + F_d). Since the held force
//      is computed once from v^n and kept over all the sub-steps, the limit is set by the COUPLING step,
//      not the grain sub-step h: v^{n+1} - v_t = (1 - a)(v^n - v_t), stable for a = beta dt / m < 2,
//      non-oscillating for a < 1 (sub-stepping does not help; measured in test_settling.cpp: error x -2
//      per step at a = 3). Bodies with a >= 1 are counted in n_explicit_unstable and nothing else is
//      done about it (the caller should cut dt, or use the semi-implicit default).
//  (e) bodies.force = held (and torque), grains.step(dt). The stepper owns bodies.force and
//      bodies.torque: both are overwritten every step (other external forces: not supported yet).
// The porosity of the next step is taken from the positions x^{n+1}: the fluid step always uses the
// porosity of the grains' latest positions, the grains the fluid force held over their sub-steps.
//
// Added mass (CoupledParameters::implicit_pressure, default on; docs/coupling.md): with (a)-(e) alone
// the fluid sees the grains' velocity v^n as given, and the pressure p^{n+1} that their solid flux
// raises reaches them only in (d), a step later. For dense grains in a liquid that loop gains more
// than one per step (the partitioned "added-mass" instability: gain ~ rho_f phi / (rho_s eps) times a
// geometric factor, independent of dt; measured x10 per step for glass beads in water). The remedy
// puts the grains' response to the pressure CHANGE into the fluid solve: a free body's velocity at
// the end of the step holds theta dt F_p / (m (1 + theta a)) (theta = 1 staggered, 1/2 in the
// corrector), so the solid flux given to the fluid is phi v - kappa grad(p^{n+1} - p^n) with the nodal
// kappa_i = sum_g lambda_i(x_g) V_g^2 theta dt / (m_g (1 + theta a_g) V_i) [m^3 s/kg] (same P1 weights
// and lumped volume as the drag; fixed bodies 0, a set with free axes as one body:
// driven_set_pressure_coupling), i.e. fluid::Solver::set_pressure_coupling, which
// adds (grad q, kappa grad(p^{n+1} - p^n)) to the continuity rows (zero normal correction flux:
// grains do not cross walls). A bed at rest under hydrostatic pressure is left exactly as it is (the
// term vanishes when p does not change). The grains still get F_p = -V grad p^{n+1} in (d). What it
// leaves out: the contact reactions (a packed bed responds less than free grains: the coupling then
// over-damps, it does not destabilise), rotation, and a cluster's other particles. The volume balance
// (porosity from positions) is untouched; the correction's domain integral is zero (test q = 1), so
// boundary fluxes balance as before, but locally the fluid's continuity differs from div(phi v^n) by
// div(kappa grad(p^{n+1} - p^n)), which max_divergence and the fluid's divergence_norm do not include.
// kappa is recomputed every step from the state: a checkpoint needs nothing new.
//
// From the unresolved to the resolved scale (docs/coupling.md, "The resolved scale"; issue 4): one
// model whose behaviour follows d / h, h the grain's local element size ((dim! |e|)^(1/dim), overlap-
// weighted). Every grain's exchange uses its node shares s_gi: lambda_i(x_g) with PCM (the above),
// the exact overlap integrals with OCM (the seed's int phi f tau = sum_g int_{V_g} f tau; for a grain
// inside one element the same weights). The drag law gets the weight w = clamp((3 - d/h) / 2, 0, 1)
// (1 for d <= h: the model above, unchanged; 0 for d >= 3 h), and the rest, 1 - w, is a Brinkman
// penalisation (Angot, Bruneau & Fabrie 1999) of the fluid inside the grain towards its RIGID
// velocity v + omega x (x_i - x_g), in clear fluid:
//  - the penalised volume (1 - w) V_g is not in the porosity nor in the solid flux (only w V_g is): the
//    fluid inside is plain fluid (eps = 1) that the penalty holds rigid (with the grain in eps, eps mu
//    fell in the cut elements, a slip layer: the resolved drag was 16-25% low in 3D);
//  - nodal gamma_i += (1 - w) gamma_i^g: C mu / h^2 (C = resolved_penalty) at the nodes inside the
//    grain, and at the outside nodes next to them the wall-shear penalty sum_{j inside} A_ij d_j /
//    (V_i d_i) (d the signed distance to the surface, A_ij = int eps mu grad N_i . grad N_j), with
//    which a locally linear wall shear is reproduced exactly: the no-slip surface lies on the grain's
//    surface to O(h^2 / R) (drag_step); v_d the rigid velocity there, assembled lumped as the law's part;
//  - the grain receives the exact reaction of what the fluid assembles (lumped), F = sum_a V_a
//    gamma_qa (u_a - v_rigid,a) and T = sum_a V_a gamma_qa (x_a - x_g) x (u_a - v_rigid,a);
//  - pressure force: the buoyancy -V_g rho_f g (the dynamic pressure and the viscous stress reach the
//    grain through the reaction) plus, for an unsteady fluid, the momentum the fluid inside gained
//    over the step, (1 + c_a) rho_f int_{V_g} (u^{n+1} - u^n) / dt, and the moment of the inner part
//    alone (a sphere or a cylinder has no rotational added mass) (force_step: the reaction carries that
//    inertia and the added mass c_a rho_f V_g one step late, unstable for light grains), the added mass
//    then taken implicitly in hold_forces (c_a = 1 cylinder, 1/2 sphere); with explicit grain drag
//    (implicit_grain_drag = false) the factor is 1 and no added mass is taken;
//  - grain side: the penalisation's reaction is the hydrodynamic force of the flow around the grain
//    moving at v^n, whose stiffness is the grain's drag, not the penalty's: the implicit factor uses
//    beta_stiff = w beta_law(eps) + (1 - w) beta_law(eps = 1) (the law in clear fluid as the estimate
//    of the resolved drag's dF/dv), and the torque is held with 1 / (1 + a + a_rot), a_rot = dt c / I,
//    c = (1 - w) 4 pi mu R^2 (2D) or 8 pi mu R^3 (3D) (a rotating cylinder's or sphere's Stokes torque);
//  - kappa (added mass, below) is weighted w: a resolved grain responds to its mean pressure gradient
//    as a rigid body, which a nodal kappa cannot express.
// The predictor-corrector scheme refuses grains with d > h (its predictor has no consistent
// penalisation reaction: u^n was held to the last mid-step velocity, not to v^n).
// Shell-sampled drag (CoupledParameters::shell_sampled_drag, 3D, default off; docs/coupling.md, "The
// semi-resolved range"). For a Stokes sphere in a uniform stream U0 the fluid velocity averaged over a
// concentric sphere of radius r >= a is exactly U0 - F / (6 pi mu r) (the direction average of the
// Oseen tensor; the sphere's degenerate quadrupole averages to zero), so the law can be given U0 from
// the shell average even where the grain's own drag has disturbed the fluid at the grain (d ~ h or
// larger): F = beta_law(d, eps = 1, |<u>_shell - v|) (<u>_shell - v) / (1 - a / r), r = max(2a, a + h),
// <u>_shell the P1 velocity averaged over 300 points of a Fibonacci sphere. beta = beta_law / (1 - a/r)
// enters the fluid implicitly with the grain's node shares as the law's beta (lumped), and the rest,
// E = beta (<u>_shell - u_g) from u^n (Picard-lagged, as beta), explicitly: the grain gets F = beta
// (u_g^{n+1} - v) + E and the fluid exactly -F (E is carried in the drag velocity, v_d's grain part
// v - E / beta: node i gets beta s_gi (v - E / beta - u_i), whose sum over the nodes is -F for any u).
// At steady state F = beta (<u>_shell - v). Such a grain is a point force: its volume is left out of
// the porosity and the solid flux (the dilute limit the relation holds in; the fluid's eps hole of a
// grain wider than the elements added its own pressure drag on top of the law's, K_h/K up to 1.12),
// its pressure force is -V_g times the pressure gradient averaged over the shell (its own disturbance,
// a harmonic dipole, averages to zero there: the ambient gradient), it has no penalisation, no torque
// from the fluid and no kappa (its volume is not in the solid flux). Rule: the shell law's weight
// sigma = sigma_scale sigma_dilute sigma_inside blends it with the default model. sigma_scale, in d / h
// (coupled_stepper.cpp, shell_scale_weight): exactly 0 for h >= 3 d (unresolved runs are the default
// model's bit for bit), 1 - (1 - t)^2, t = (d/h - 1/3) / (1/3), up to d/h = 2/3, 1 up to d/h = 3, then
// linear to 0 at d/h = 4 (the resolved penalisation alone); in that hand-over the penalisation's
// weight is geometric in the penalty, (1 - w0) s p_min^(1 - s), s = 1 - sigma_scale, p_min = h^2 /
// (C a^2), the shell law taking the rest (a linear weight saturates: the penalty holds the fluid at a
// few per cent of its weight, a 5% step). sigma_dilute = 1
// while the neighbours' solid fraction at the grain's nodes (share-weighted, its own volume excluded)
// is at most 0.05, 0 from 0.10 (in a bed the neighbours screen the disturbance and 1 / (6 pi mu r) is
// wrong), linear between; sigma_inside = 1 with the whole shell inside the mesh, 0 with 90% of it,
// linear between (a point outside counts as fluid at rest, as at a fixed wall; a point beyond a
// periodic face samples its image, since 2026-12-14). In the d/h ramps (sigma_scale < 1) the dilute
// and inside weights blend linearly: with k = sigma_dilute sigma_inside the grain gets k times the d/h blend above and
// 1 - k of the default model: shell law's share (its beta, E and pressure force) sigma_eff = k (1 - (1 - sigma_scale)
// w0 - P), P = (1 - w0) s p_min^(1 - s), the law's w - sigma_eff = (1 - k sigma_scale) w0 with law_weight w = 1 - k P -
// (1 - k)(1 - w0), the penalisation's 1 - w; its volume (w - sigma_eff) V_g in the porosity (w0 the element-size
// weight). Counted in CoupledReport::n_shell_sampled (sigma_eff > 0); sigma_eff per grain in shell_law_weight(). The
// total-force blend (stepper_weights.hpp, total_force_blend; written 2026-12-14, off for its buoyancy defect, corrected
// and on in session 12, and OFF again the same day: a free grain settling onto a wall got a kick of -2.76 W at its
// onset, the fluid's lambda going 0 -> 1 in one step of the shell's inside weight,
// SemiResolved.ShellSampledFreeGrainCrossesTheWallOnsetWithoutAKick; the linear blend runs, +5% at a wall's onset). For
// a grain with k < 1: the linear blend of the weights above was not a blend of the forces, the penalisation's blockage
// saturating at a small weight (a penalty of 0.02 C mu / h^2 still holds the fluid inside the grain), so that at a wall
// the drag at k = 0.8-0.95 exceeded both the shell law's and the default model's by 3-8% (+5% at the onset). The grain
// carries
//   k (F_s + P_shell) + (1 - k)(D + P_default),
// D the default model's drag at its full weight (law part w0 beta_law (u_g - v), the penalisation's
// reaction R), P_default = B + P_dyn its pressure force, B = -V_g rho_f g, P_dyn = -w0 V_g (grad p -
// rho_f g), P_shell = B - V_g (<grad p>_shell - rho_f g), F_s = beta (U - v) with U = <u>_shell +
// (k F_s + (1 - k)(D + P_dyn)) a / (r beta) (for ANY force inside the shell the shell average of its
// Stokes disturbance is F / (6 pi mu r), the Oseen tensor's mean over a sphere; the hydrostatics
// disturb nothing and are kept out). The fluid holds the default model at the weight lambda (law
// lambda w0, penalisation lambda (1 - w0), volume lambda w0 V_g): 1 up to k = 0.97, linear to 0 at 1
// (continuous with the shell law alone; R at lambda < 1 stands for the full one). The grain's pressure
// force is B + lambda P_dyn + k (P_shell - B) (the part whose reaction the porosity carries, and the
// shell's ambient gradient), its drag the rest:
//   G = (k beta (<u>_shell - v) + (1 - k)(D + P_dyn)) / (1 - k a / r) - lambda P_dyn,
// beta k / (1 - k a / r) implicit with the node shares, the law lambda w0 beta_law and R implicit, the
// rest explicit (Picard, from the state; a restart needs nothing new); at rest every part but B vanishes.
// In the d/h ramps (sigma_scale < 1) its share mu falls from 1 at sigma_scale = 1 to 0 at sigma_scale =
// 1 - min(1 - k, 0.1), the linear blend taking 1 - mu (weights, drag and pressure force mixed), so
// nothing jumps at the ramps' ends; where k = 1 the linear blend runs, as before. The session-11
// version gave a fixed grain in a fluid at rest 1.32-1.58 times Archimedes' buoyancy (the default's
// hydrostatic pressure force in D and k times the shell's on top:
// SemiResolved.ShellSampledBlendKeepsArchimedesInAFluidAtRest) and made the porosity and penalisation
// jump at k -> 1 and at the ramps' ends (...HandsOverToTheShellLawWithoutAJump, ...HasNoJumpAtTheRampEnds).
// Measured (docs/coupling.md, "The shell law across the scales" and "beyond the fixed sphere"): the
// drag continuous across both ramps in d/h and the dilute blend; at a wall the linear blend adds +5%
// at the onset (3-8% above both models at k = 0.8-0.95; +0.061 against the bound 0.050 of
// the check ShellSampledLawLeavesAWallWithNoStepOfItsOwn); the total-force blend is within 0.7-2.6% of
// the two models' linear interpolation there (-0.007 at the onset) and keeps Archimedes to 1e-7; and the
// default model has jumps of its own at a wall (up to +0.12 of the drag in a step of 0.05 d at d/h
// 1.8), which any blend carries with its weight 1 - k. It is refused in 2D (Stokes' paradox: no such
// relation for a cylinder).
// Dense beds at h ~ d (CoupledParameters::dense_bed_smoothing, default off; docs/coupling.md, "Dense
// grains at the semi-resolved scale"). The weights above hand a grain to the penalisation from d = h,
// which in a dense bed fails: the penalisation needs the PORES resolved (gaps of a fraction of d), and
// the law's part, with only w V_g in the porosity, sees a looser bed; a simple cubic bed at phi = 0.34
// got 0.36 of its law's drag at d/h 1.7 and 2.6. And the law alone drifts once h ~ d, its
// porosity and sampled velocity varying from node to node (1.05-1.11 at h = 1.15 d). The rule, for a
// grain whose neighbours are dense (their solid fraction in a ball of radius 3a, exact ball-ball
// overlaps, weight 0 up to 0.05 and 1 from 0.10) and h < 3 d:
//  - the law keeps the grain up to d = 6 h (from there the penalisation alone; in a dense array it is
//    within 2-8% of the array's drag at d/h 6-14): law weight 1 - (1 - w0) s p_min^(1 - s), s = 1 -
//    dense (the shell law's geometric hand-over in the penalty, for the partly dense);
//  - the law's fields are smoothed by D^k, D = I - tau M^-1 K, an explicit diffusion over a Gaussian of
//    width sigma = dense_smoothing_width d, weighted as the shell law's rise in d/h (0 for h >= 3 d, 1
//    from h = 1.5 d; Sun & Xiao 2015's diffusion-based averaging): the porosity and solid flux, the
//    drag coefficient and the beta-weighted drag velocity (as densities), the implicit-pressure kappa,
//    and the fluid velocity the law sees (D^k u, sampled with the grain's shares; D^k is the adjoint of
//    the smoothed drag, so the fluid still receives exactly minus the grains' drag), the volume
//    sum V_i phi_i kept to round-off (K with its positive off-diagonals moved onto the diagonal: an
//    M-matrix, phi >= 0). The grain's pressure force is unsmoothed.
// Exactly the default model where every grain has h >= 3 d or dilute neighbours. A grain the rule holds
// dense does not take the shell law (its ball test overrides the shell's nodal one). Periodic faces
// (session 10): the ball test counts the neighbours' periodic images, and the smoothing treats a node
// and its images as one node (rows summed, volumes added, the field their volume-weighted mean), so
// its kernel wraps round the box. Measured: 1.000-1.006 of the law from h = 3.07 d to d/5 for a simple
// cubic bed (OCM; PCM 1.006 at h >= 1.5 d), 0.986-1.012 for a random one at phi = 0.30 from h = 3 d to
// d/3 (docs/coupling.md).
// Limits: the smoothing reflects at walls and open boundaries, one operator for all grains (the widest kernel at each
// element's nodes), cost k = ceil(max_i sum_j |K_ij| / V_i) passes over the bed's elements per smoothed
// field (measured on Kuhn cells, sigma = d: 1, 7, 25, 55, 97, 163 at d/h 0.43, 0.87, 1.7, 2.6, 3.5,
// 5.2); refused with exact_momentum.
// Resolved grains need the fluid's symmetric stress (fluid::Parameters::symmetric_stress) for their
// torque: with div(eps mu grad u) the torque on a spun disk came out at 0.69 of the exact one.
//
// Exact momentum (CoupledParameters::exact_momentum, staggered only, off by default; docs/coupling.md
// "How momentum is exchanged"): after the grains' sub-steps each unresolved law grain q (w = 1, no shell
// law; of a fixed set, that set's rigid part: along its free axes, its rotation's dw n x r_q, a wheel's
// P dv_c + dw n x r_q) hands the fluid dt beta_q (v_b^{n+1} - v_b^n), through its node shares, as a velocity
// change of the nodes with the fluid's mass weights int rho eps_h N_i, and its pressure force is the
// adjoint of the fluid's pressure rows, -V_g sum_i s_gi G_i with G_i = int N_i grad p_h / V_i (instead of
// -V_g grad p in its element; a periodic node's copies one node, their integrals over their summed volume):
// then the fluid's discrete momentum change plus the grains' is zero to round-off every step in a periodic
// box, with any sub-steps and contacts (give_backward_euler_impulse; tests/coupling/test_momentum.cpp,
// test_free_sets_periodic.cpp at the periodic faces). A node with a velocity condition keeps it: the kick's part
// along its prescribed directions (a wall or velocity node: all of it; a slip node: its normals) goes to the
// boundary, added to the fluid's force there (fluid::Solver::add_boundary_impulse; boundary_impulse()), as the
// drag assembled in its rows does through the reaction: in a walled box fluid + grains + the walls' forces
// balance per step, up to the pressure on the walls' solid share, int p_h grad eps_h + sum F_p = -oint p_h phi_h n,
// in the grains' force, not force(name) (test_wall_kick.cpp). Refused with the predictor-corrector, explicit grain
// drag, a steady fluid or BDF2. It stays stable (it moves momentum, it adds none) but the slip of a stiffly coupled
// pair then decays by (1 + A a)/((1 + A)(1 + a)) per step instead of 1/((1 + A)(1 + a)) (a = beta dt / m, A = beta dt /
// m_fluid of the grain's nodes): each side is implicit only in its own velocity, so an exact exchange
// needs the fluid solve to contain the grains' response to u^{n+1} (a rank-one block per free grain; for
// grains held by contacts, the contact solve): not written, hence off by default.
//
// Drag linearisation (CoupledParameters::drag_linearisation, default automatic; docs/coupling.md "The drag's
// slip dependence: Picard or Newton"). Picard: beta = beta(s^n), s = |u - v| at the step's start, frozen.
// A light body at its drag balance (b = beta dt / m >> 1) then maps its slip to about the balance of
// beta(s^n), a fixed-point map of gain -k b / (1 + b), k = d ln beta / d ln s (slip_exponent, drag.hpp):
// the slip rings (session 20, the light hinged flap). Newton: the law's part w_law beta (u - v) is taken
// as beta (1 + k) (u^{n+1} - v^{n+1}) - beta k (u^n - v^n), k = max(0, slip_exponent) at the start's
// slip: the implicit coefficient beta (1 + k) on BOTH sides where beta was (gamma, the grains' implicit
// factors, kappa, a set's stiffness, exact_momentum's impulse: all from beta_ / beta_stiff_), and the
// explicit E = -beta k (u_g^n - v^n) handed to the fluid through the drag velocity as the shell law's E
// (v - E / beta), so that the exchange stays exact for any u^{n+1}. It is the tangent of F = beta(s) s
// along the slip and isotropic across it (the exact tangent beta (I + k s s^T / s^2) is a tensor, which
// the fluid's scalar gamma cannot take): across the slip it is over-implicit by beta k (an O(dt) damping
// of the slip's turning), and at a steady state (s^{n+1} = s^n) it is the law exactly. k < 0 (Di Felice's
// and Rong's chi(Re) in dense beds at Re ~ 1, down to -0.014) is clamped to 0: Picard's gain -k b/(1 + b)
// is then positive (monotone), and beta (1 + k) < beta would weaken the implicit step. Applies to the law
// part of every grain (free grains, clusters, fixed sets with free axes or free rotation, prescribed
// bodies: for the fluid the same tangent in u); not to the shell law's part (its beta is Picard-lagged
// in the shell's slip, its E already explicit), the penalisation (linear in the slip: k = 0) nor the
// total-force blend (off). Refused with explicit grain drag. In the predictor-corrector both drag steps take
// it: the predictor's about u^n - v^n (a staggered step's), the corrector's about the mid-step slip u^n(x*) - v_mid,
// whose E the fluid (drag velocity) and the corrected grains (held force, trapezoidal beta') share; its slip error
// factor is then the trapezoid's with beta (1 + k), (1 - (1 + k) a/2) / (1 + (1 + k) a/2) for a lone grain, where
// Picard's lag adds -k a (1 + lambda_P) / (2 + a) (lambda_P the predictor's factor) and can exceed 1 in magnitude
// (docs/coupling.md, "Newton in the predictor-corrector"). A restart needs nothing new (k from the state). automatic
// (case key "auto"; docs/coupling.md "auto"): per free body and driven set, the tangent with the weight theta of
// DragAmplification::tangent_weight (k replaced by theta k above), which makes the linearised slip error's factor per
// step zero where Picard's, (1 - ring) / (1 + a), is negative, and theta = 0 (Picard, bit for bit) where it is not;
// from the step's start state (nothing new in a checkpoint); picard with the predictor-corrector and explicit grain
// drag (choose_drag_linearisation).
//
// Schemes (CoupledParameters::scheme; docs/coupling.md):
// - staggered (default): (a)-(e) above; backward Euler in the drag, first order, L-stable.
// - predictor_corrector: (P) the grains are advanced over dt with the fluid force of the start (u^n,
//   p^n at x^n, drag backward Euler) to x*, v*; (C) porosity and solid flux at x*, v*, the drag
//   coefficient and the fluid's drag velocity from the mid-step slip u^n(x*) - (v^n + v*)/2, one fluid
//   step; the grains are restored (GrainSystem::save/load) and advanced again with the trapezoidal
//   mean of the start's and the new fluid's pressure force and fluid velocity, the drag implicit with
//   weight 1/2: held = (F - (a/2) m g)/(1 + a/2), F = (F_p^n + F_p^{n+1})/2 + beta ((u^n + u^{n+1})/2
//   - v^n). Second order in the drag relaxation (tests/coupling/test_schemes.cpp), A-stable but not
//   L-stable: for a = beta dt / m > 2 the slip error alternates in sign while it decays (counted in
//   n_trapezoid_oscillating). Costs a second grain step per coupled step; the exchanged momentum is
//   equal and opposite only to second order within a step. It starts from the fluid's state at t^n, so
//   the initial pressure should be consistent (hydrostatic), or the first predictor misses buoyancy.
#include <algorithm>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "grainflow/coupling/centroid_transfer.hpp"
#include "grainflow/coupling/drag.hpp"
#include "grainflow/coupling/overlap_transfer.hpp"
#include "grainflow/fluid/solver.hpp"
#include "grainflow/grains/grain_system.hpp"
#include "grainflow/mesh/mesh.hpp"
#include "grainflow/mesh/point_locator.hpp"

namespace grainflow::coupling {

enum class PorosityMethod { centroid, overlap };  // PCM (default), OCM
// Time coupling of grains and fluid (file comment, "Schemes"): staggered (default, one grain step,
// backward Euler in the drag) or predictor-corrector (two grain steps per fluid step, trapezoidal
// in the drag: second order, not L-stable).
enum class CouplingScheme { staggered, predictor_corrector };
// Case-file names ("staggered", "predictor_corrector") and back; an unknown name throws
// grainflow::Error listing the known ones (where: the case-file location for the message).
std::string_view coupling_scheme_name(CouplingScheme scheme);
CouplingScheme coupling_scheme_from_name(std::string_view name, const std::string& where = "coupling scheme");

// How the drag's dependence on the slip enters a step (file comment, "Drag linearisation"): picard
// (default: beta at the step's start slip, frozen), newton (its tangent along the slip) or automatic (case
// key "auto": per body or driven set, the tangent with DragAmplification::tangent_weight, 0 where Picard's
// step does not ring).
enum class DragLinearisation { picard, newton, automatic };

// The factor by which one staggered step multiplies a body's slip error about its drag balance, linearised
// (file comment, "Drag linearisation"; docs/coupling.md), for one mode of its motion: the grains q of the
// body move at t_q per unit of the mode's velocity (a free body's translation along a unit e: t_q = e; a
// rotating set's angle: t_q = n x r_q), M the mode's inertia (mass, moment of inertia), beta_q the grain's
// implicit drag coefficient, p_q its law part (w - sigma) beta_law and k_q >= 0 its slip exponent, s_q its
// unit slip, the fluid's velocity held:
//   a      = dt sum_q beta_q |t_q|^2 / M                       (the implicit factor),
//   ring   = dt sum_q p_q k_q (s_q . t_q)^2 / M                 (beta's change with the mode's slip),
//   across = dt sum_q p_q k_q (|t_q|^2 - (s_q . t_q)^2) / M     (the tangent's over-implicit part across the slip).
// With the tangent taken with weight theta (implicit beta (1 + theta k), explicit -beta theta k (u^n - v^n);
// theta = 0 Picard, 1 Newton) the factor is (1 - ring + theta (ring + across)) / (1 + a + theta (ring + across)),
// increasing in theta: Picard (1 - ring) / (1 + a), Newton (1 + across) / (1 + a + ring + across); a lone grain
// along its slip (1 - k a) / (1 + a) and 1 / (1 + (1 + k) a). Picard's alternates in sign (rings) for ring > 1.
// tangent_weight: the theta that makes the factor 0 there, (ring - 1) / (ring + across) (< 1), and 0 where
// Picard's is not negative: drag_linearisation = automatic's weight, continuous in the state (a hard switch to
// Newton where Picard rings left kicks at each switch: the light flap's alternation 0.45 %, Newton's 0.13 %).
struct DragAmplification {
  double a = 0.0, ring = 0.0, across = 0.0;
  double factor(double theta) const {
    return (1.0 - ring + theta * (ring + across)) / (1.0 + a + theta * (ring + across));
  }
  double picard() const { return factor(0.0); }
  double newton() const { return factor(1.0); }
  double tangent_weight() const { return ring > 1.0 ? std::min(1.0, (ring - 1.0) / (ring + across)) : 0.0; }
};

struct CoupledParameters {
  DragLaw drag = DragLaw::schiller_naumann;
  PorosityMethod porosity = PorosityMethod::centroid;
  double max_solid_fraction = 0.9;  // phi above it is clamped (and counted): eps >= 1 - this
  CouplingScheme scheme = CouplingScheme::staggered;
  bool implicit_grain_drag = true;  // false: explicit drag on the grains (see the file comment)
  bool compute_divergence = true;   // CoupledReport::max_divergence (one pass over the elements)
  // Implicit pressure coupling (file comment, "Added mass"): the fluid solve includes the grains'
  // velocity response to the change of pressure over the step.
  bool implicit_pressure = true;
  // Resolved scale (file comment, "From the unresolved to the resolved scale"): the penalisation
  // coefficient of a grain larger than the elements is resolved_penalty mu / h^2 per unit grain
  // volume (h: the grain's local element size). It must make the Brinkman layer sqrt(mu / gamma) much
  // thinner than an element; it has no effect on grains with d <= h.
  double resolved_penalty = 1000.0;
  // Shell-sampled Stokes law (file comment, "Shell-sampled drag"; 3D only, off by default here; the
  // case key's default is on in 3D): a dilute grain's law sees the fluid velocity averaged over a sphere
  // of radius r = max(2a, a + h) around it, corrected by the exact Stokes relation for that average,
  // instead of its share-averaged velocity, weighted in d / h (0 for h >= 3 d and d >= 4 h, 1 from
  // d/h = 2/3 to 3); blended with the default model where the neighbours' solid fraction goes from
  // 0.05 to 0.10 or the shell leaves the mesh.
  bool shell_sampled_drag = false;
  // Exact momentum exchange per step (staggered scheme, unresolved law grains; file comment, "Exact
  // momentum"; docs/coupling.md): after the grains' sub-steps the fluid is given the impulse
  // dt beta (v^{n+1} - v^n) that the grain side's backward Euler took and the fluid (given v^n) did not,
  // and the law grains' pressure force is the adjoint of the fluid's pressure term, so that fluid +
  // grains conserve momentum to round-off every step (periodic box; at a node with a velocity condition
  // the kick goes to the boundary's force). Off by default: it is stable but
  // the fluid-grain slip then decays only by (1 + A a)/((1 + A)(1 + a)) per step (a = beta dt / m,
  // A = beta dt / m_fluid), i.e. stiff drag limits the step's accuracy again.
  bool exact_momentum = false;
  // Dense grains at the semi-resolved scale (file comment, "Dense beds at h ~ d"; docs/coupling.md,
  // "Dense grains at the semi-resolved scale"): where a grain's neighbours are dense (their solid
  // fraction in a ball of radius 3a, weight 0 up to 0.05 and 1 from 0.10; the ball is not cut by walls,
  // so a bed's wall layer reads less dense) and h < 3 d, the law's part of the exchange (porosity,
  // solid flux, drag coefficient and velocity, and the fluid velocity the law sees) is smoothed by a
  // diffusion over a Gaussian width dense_smoothing_width d, and the law keeps the grain up to d = 6 h,
  // the penalisation alone from there (a step). Exactly the default model where every grain has
  // h >= 3 d. Verified in 3D only. Refused with exact_momentum.
  bool dense_bed_smoothing = false;
  double dense_smoothing_width = 1.0;  // Gaussian standard deviation of the smoothing kernel / d
  // Drag linearisation (file comment, "Drag linearisation"; docs/coupling.md): picard (beta(s^n) frozen) or
  // newton (beta (1 + k) implicit on both sides and -beta k s^n explicit, k = d ln beta / d ln s). Staggered
  // scheme with implicit grain drag only. automatic: the tangent with weight theta for the grains of the bodies and
  // driven sets whose Picard step rings (DragAmplification::tangent_weight), picard elsewhere; with the
  // predictor-corrector or explicit grain drag it is picard (no refusal: it is the default, session 23).
  DragLinearisation drag_linearisation = DragLinearisation::automatic;
};

struct CoupledReport {
  fluid::StepReport fluid;
  grains::StepReport grains;
  int n_outside_mesh = 0;      // grains whose centre is outside the mesh (no coupling for them)
  int n_outside_validity = 0;  // grains with (Re, eps) outside the drag law's validity range
  int first_outside_validity = -1;
  double first_outside_reynolds = 0.0, first_outside_porosity = 1.0;  // that grain's (Re, eps), as checked
  int n_porosity_clamps = 0;       // nodes where phi > max_solid_fraction was clamped
  double max_solid_fraction = 0;   // largest nodal phi before the clamp
  // Grain volume given to the porosity [m^3 or m^2]: sum of w V_g less the shell-sampled parts (a resolved
  // grain's penalised part and a shell-sampled grain are plain fluid in eps); the volume balance's solid side.
  double porosity_grain_volume = 0;
  double max_implicit_factor = 0;  // largest beta dt / m over the bodies
  int n_explicit_unstable = 0;     // explicit drag only: bodies with beta dt / m >= 1 (file comment)
  // Predictor-corrector only: bodies with beta dt / m > 2, where the trapezoidal drag's factor
  // (1 - a/2)/(1 + a/2) per step is negative (the slip error alternates in sign while it decays).
  int n_trapezoid_oscillating = 0;
  grains::StepReport grains_predictor;  // predictor-corrector: the predictor's grain step
  // Largest |div(eps u) + div(phi v)| at the element centroids (after the fluid step) [1/s], and the
  // fluid's own L2 norm of the discrete residual (fluid.divergence_norm).
  double max_divergence = 0;
  // Grains wider than their elements (d > h), where the resolved penalisation takes over from the drag
  // law (file comment), and the largest d / h.
  int n_resolved = 0;
  double max_resolution = 0;
  // shell_sampled_drag only: grains whose drag used the shell-sampled law, alone or blended with the
  // default model (sigma > 0; the others: neighbours' solid fraction of 0.10 or more, or less than 90%
  // of the shell inside the mesh).
  int n_shell_sampled = 0;
  // dense_bed_smoothing only: grains whose law part is smoothed (width > 0), and the explicit diffusion
  // steps of the smoothing (0: none, the default model exactly).
  int n_dense_smoothed = 0;
  int smoothing_steps = 0;
  // drag_linearisation = newton or automatic: grains whose law part took the tangent this step (theta k > 0).
  int n_newton_drag = 0;
  // CPU time of the step (process CPU, all threads) [s]: the grains' sub-steps (both grain steps of the
  // predictor-corrector) and the stepper's own work (porosity, drag, forces: the step less the fluid's
  // step and the grains'); bench/coupling reports the split.
  double grain_seconds = 0.0, coupling_seconds = 0.0;
};

template <int dim>
class CoupledStepper {
 public:
  using Point = Vec<dim>;
  using Spin = typename Dim<dim>::Spin;

  // All references must outlive the stepper; the fluid solver must be built on `mesh`.
  CoupledStepper(grains::GrainSystem<dim>& grains, fluid::Solver<dim>& fluid, const mesh::Mesh<dim>& mesh,
                 CoupledParameters parameters = {});
  ~CoupledStepper();

  CoupledReport step(double dt);
  // The porosity and solid flux of the grains' present positions, given to the fluid as step (a) does,
  // without stepping (the case driver's state at t = 0); the report holds the porosity's counters.
  CoupledReport update_porosity();
  // Throws the grains::GrainError a step throws for grains wider than their elements (d > h) with the centroid
  // porosity or the predictor-corrector (drag_exchange.cpp), naming the grain of the largest d / h, for the
  // stencils of the last porosity step: after update_porosity, the grains at t = 0 (the case's build refuses
  // them there, before any output; a step still refuses grains that come into finer elements later). Nothing
  // with the staggered scheme and OCM, or no such grain.
  void check_resolved_grains() const;

  // Nodal fields of the last step (node-major as the fluid's): porosity (after the clamp), solid
  // flux, drag coefficient gamma [kg/(m^3 s)], drag velocity v_d (beta-weighted grain velocity; both from the
  // implicit beta (1 + k) and v - E / beta with drag_linearisation = newton: "Drag linearisation").
  const std::vector<double>& porosity() const { return eps_; }
  const std::vector<double>& solid_flux() const { return phi_v_; }
  const std::vector<double>& drag_coefficient() const { return gamma_; }
  const std::vector<double>& drag_velocity() const { return drag_velocity_; }
  // Implicit pressure coupling kappa [m^3 s/kg] (empty when off; file comment, "Added mass").
  const std::vector<double>& pressure_coupling() const { return kappa_; }
  // Its per-grain terms of the last step with implicit_pressure, before they are scattered to the nodes
  // [V^2 s/kg]: a free grain's w_g V_g^2 theta dt / (m (1 + theta a)) (w_g its porosity_share), a free set's from
  // driven_set_pressure_coupling (file comment there); not updated while implicit_pressure is off.
  const std::vector<double>& grain_pressure_coupling() const { return kappa_grain_; }
  const std::vector<double>& lumped_nodal_volume() const { return pcm_.nodal_volume(); }
  // Per grain (particle) of the last step: beta [kg/s] (the drag law's and the resolved penalisation's,
  // file comment; with drag_linearisation = newton the law's part is the implicit beta (1 + k), so that
  // beta (u - v) is not the drag then: fluid_force - pressure_force is, E included), fluid velocity at the
  // grain after the fluid step (its P1 value averaged with the grain's node shares: at the centre for PCM,
  // over the grain for OCM), fluid force on it (F_p + F_d, not the held one) [N], and fluid torque about its
  // centre [N m] (zero unless resolved).
  const std::vector<double>& exchange_coefficients() const { return beta_; }
  const std::vector<Point>& fluid_velocity_at_grains() const { return u_grain_; }
  const std::vector<Point>& fluid_force() const { return force_; }
  // The grains' centres the last step's fluid step saw (staggered: x^n; predictor-corrector: the predicted
  // x*) and, per fixed group, a freely rotating set's predicted centre (set by the predictor-corrector's
  // steps only; 0 for other groups): with x^n and c^n the corrector's held torque's lever arms, the mean
  // of x^n - c^n and x* - c* (hold_driven_sets).
  const std::vector<Point>& fluid_step_centres() const { return x_; }
  const std::vector<Point>& predicted_rotation_centres() const { return predicted_rotation_centre_; }
  // Its pressure part F_p (the rest, fluid_force - pressure_force, is the drag: the law's and the
  // resolved penalisation's reaction); the predictor-corrector's is the trapezoidal mean.
  const std::vector<Point>& pressure_force() const { return pressure_force_; }
  const std::vector<Spin>& fluid_torque() const { return torque_; }
  // Per fixed group of the grain system (GrainSystem::set_fixed_group; a case's fixed_tags()), the
  // fluid's force [N] and torque [N m] on its bodies in the last step: the sum of fluid_force over its
  // particles, the torque the sum of each body's about its own centre (particles' r x F and their
  // resolved torque), as GrainSystem::fixed_force reports the contacts'. It is the reaction of what the
  // fluid step received: the drag at the fluid's end-of-step velocity u^{n+1} and the body's prescribed
  // velocity (the implicit part as the fluid assembled it; a fixed body has no backward-Euler gap, its
  // velocity does not change), the pressure force -V grad p^{n+1} (whose reaction the fluid takes
  // through the porosity), the resolved penalisation's reaction plus the inner fluid's momentum change
  // (once: no added mass, force_step); the predictor-corrector's is that of
  // its corrector's fluid step (at x*, towards the mid-step velocity), not the grains' trapezoidal mean.
  // Constant over the step, so it is its mean over the step. Empty when no body is fixed.
  const std::vector<Point>& fixed_fluid_force() const { return fixed_force_; }
  // exact_momentum only (file comment, "Exact momentum"): per node (dim values, node-major) the part of the last
  // step's kick that its velocity condition passed on to the boundary [N s; N s/m in 2D], all of it at a wall or
  // velocity node, the normal part at a slip node (a periodic copy's at its representative); the fluid's
  // force(name) holds it over dt until its next solve. Empty without exact_momentum.
  const std::vector<double>& boundary_impulse() const { return boundary_impulse_; }
  // What an error calls fixed group k (a case's "grains[1] (tag \"piston\")"; coupled_run.cpp); empty or
  // missing: "fixed group k".
  void set_fixed_set_names(std::vector<std::string> names) { fixed_set_names_ = std::move(names); }
  const std::vector<Spin>& fixed_fluid_torque() const { return fixed_torque_; }
  // Weight of the drag law in the exchange (1: unresolved, d <= h; 0: resolved, d >= 3 h).
  const std::vector<double>& law_weight() const { return law_weight_; }
  // shell_sampled_drag only: per grain, the shell law's weight sigma in its drag (1: the shell law
  // alone; 0: the default model; file comment, "Shell-sampled drag").
  const std::vector<double>& shell_law_weight() const { return shell_sigma_; }
  // Per grain, the part of its volume in the porosity and the solid flux over V_g (w less the shell
  // law's part: 1 for an unresolved law grain, 0 on the shell law alone).
  double porosity_share(std::size_t g) const { return law_weight_[g] - shell_blend_[g]; }
  // Per grain, its local element size h (file comment, "From the unresolved to the resolved scale"), on
  // which the weights in d / h depend; 0 outside the mesh.
  const std::vector<double>& element_size() const { return element_size_; }
  // dense_bed_smoothing only: per grain, the weight of the dense-bed rule (0: dilute neighbours, 1:
  // dense) and the smoothing kernel's width [m] (0: not smoothed).
  const std::vector<double>& dense_weight() const { return dense_weight_; }
  const std::vector<double>& smoothing_width() const { return smoothing_width_; }
  // Applies the dense-bed smoothing of the last porosity step, D^k with D = I - tau M^-1 K (a nodal
  // field with nc components per node, node-major); the identity when nothing is smoothed.
  void smooth(std::vector<double>& field, int nc) const;
  const CoupledParameters& parameters() const { return parameters_; }

  // P1 interpolation of a node-major field with `nc` components at x (hint: element, updated); false
  // outside the mesh.
  bool interpolate(const std::vector<double>& nodal, int nc, const Point& x, int& hint, double* out) const;

 private:
  void gather_grains();
  void porosity_step(CoupledReport& report);
  // dt: the step's (drag_linearisation = automatic's choice; 0 in the predictor-corrector, where it is picard).
  void drag_step(CoupledReport& report, double dt = 0.0);
  // drag_linearisation = automatic (file comment, "Drag linearisation"): per free body and driven fixed set,
  // the largest DragAmplification::tangent_weight theta of its modes, applied to its grains' beta_, beta_stiff_
  // and shell_explicit_ from the auto_* parts drag_step kept (newton's arithmetic with theta k for k).
  void choose_drag_linearisation(double dt, CoupledReport& report);  // (drag_linearisation.cpp)
  // Per grain: its k (0: not eligible), law part p = (w - sigma) beta_law, shell part sigma beta_shell, free
  // part (1 - w) beta_free, slip u_g - v; per body and per fixed group, the tangent's weight theta.
  // k is evaluated by choose_drag_linearisation (for the bodies its screen keeps) from the grain's eps and the
  // law's beta per sphere (0: not eligible, the shell law alone or the total-force blend).
  std::vector<double> auto_k_, auto_law_, auto_shell_, auto_free_, auto_eps_, auto_beta_sphere_;
  std::vector<Point> auto_slip_;
  std::vector<double> auto_body_theta_, auto_group_theta_, auto_group_factor_;
  std::vector<Eigen::Matrix<double, dim, dim>> auto_ring_;  // per cluster: sum_q p_q k_q s_q s_q^T
  std::vector<double> auto_body_stiff_, auto_body_trace_;   // per body: sum beta_stiff, sum p k
  std::vector<int> auto_body_count_;                        // per body: its grains with k > 0
  void force_step(double dt, CoupledReport& report);
  // Nodal kappa of the implicit pressure coupling from beta_ (drag implicit with weight theta) and
  // hands it to the fluid (an empty field when parameters_.implicit_pressure is off).
  void pressure_coupling_step(double dt, double theta);
  // Per grain from the fluid's current fields: u_grain_ (share-weighted) and pressure_force_
  // (-integral of grad p over the grain).
  void evaluate_fluid_fields();
  // Node shares and element fractions of every grain from the transfer in use (after its locate).
  void build_stencils();
  // Dense-bed smoothing (file comment): per grain its dense weight, law weight and kernel width (from
  // build_stencils, eps_ holding phi), then the diffusion operator's elements and steps (dense_bed.cpp,
  // with smooth, find_periodic_pairs and check_periodic_sizes).
  void dense_weights();
  void build_smoothing();
  // The fluid velocity the grains' law sees: the fluid's, or its smoothed copy D^k u (the adjoint of the
  // smoothed drag: the exchange stays exact).
  const std::vector<double>& velocity_for_grains();
  // Per grain: the fluid force F_p + F_d and torque, with u the share-averaged fluid velocity of each
  // grain and v_ (the law's part), and u_nodal with the rigid motion (v_held, omega_held) that the
  // fluid step held the grains' inside to (the penalisation's part).
  void exchange_forces(const std::vector<Point>& u, const std::vector<double>& u_nodal,
                       const std::vector<Point>& v_held, const std::vector<Spin>& omega_held);
  // The exact reaction (force, torque about its centre) of the fluid's penalisation term on the
  // resolved part of grain q, from the nodal velocity u and the grain's rigid motion (v, omega).
  void resolved_reaction(std::size_t q, const std::vector<double>& u, const Point& v, const Spin& omega, Point& force,
                         Spin& torque) const;
  // The nodal field sum_g weight_g value_g s_gi / V_i over the grains' node shares (nc = 1 or dim).
  template <int nc>
  void scatter(const double* value, const double* weight, std::vector<double>& out);
  // bodies.force / torque from the per-grain force_ (drag evaluated with v^n) and beta_, with the
  // drag implicit with weight theta (1: backward Euler, 1/2: trapezoidal); lever arms from `centres`, and
  // in the corrector (`predicted`, the grains' centres at x*) the torque's the mean of those and the
  // predicted ones about predicted_body_centre_ (a cluster's torque that turns with it: the start's arms
  // alone made it first order in the angle, as the rotating sets', hold_driven_sets).
  void hold_forces(double dt, double theta, const std::vector<Point>& centres, CoupledReport& report,
                   const std::vector<Point>* predicted = nullptr);
  // The held force and implicit factor of the fixed sets with free axes, and the held torque and
  // implicit rotational factor of the freely rotating sets (hold_forces' last stage; lever arms from
  // `centres`, the grains' centres at the bodies' present state). In the corrector the held torque's
  // lever arms are the mean of the start's and the predicted ones (`predicted`, the grains' centres at x*,
  // and predicted_rotation_centre_), as the held force is the mean of the two ends' (a torque that turns
  // with the set: the start's arms alone made the corrector first order in the angle; the implicit
  // factors keep the start's arms, their error is O(dt) times the step's O(dt) velocity change).
  void hold_driven_sets(double dt, double theta, const std::vector<Point>& centres, CoupledReport& report,
                        const std::vector<Point>* predicted = nullptr);
  // A freely rotating set's centre (pivot or centre of mass) and unit axis (2D: the 1-vector 1).
  Point rotation_centre(int group) const;
  Spin rotation_axis(int group) const;
  // Per fixed group, a freely rotating set's centre when hold_driven_sets held it (exact_momentum).
  std::vector<Point> rotating_centre_;
  // Per fixed group, a freely rotating set's centre at the predictor's end (the corrector's lever arms).
  std::vector<Point> predicted_rotation_centre_;
  // Per body, its centre at the predictor's end (the corrector's lever arms of a cluster's torque, hold_forces).
  std::vector<Point> predicted_body_centre_;
  // kappa_grain_ of the grains of fixed sets with free axes and of freely rotating sets (pressure_coupling_step).
  void driven_set_pressure_coupling(double dt, double theta);
  // A set with free axes: its mass (the motion's `mass` if given, else its bodies'), the sum of its
  // bodies' beta_body_ and its number of bodies (hold_driven_sets, driven_set_pressure_coupling)
  struct DrivenSetSums {
    double mass = 0.0, beta = 0.0;
    int n_members = 0;
  };
  DrivenSetSums driven_set_sums(int group) const;
  // fixed_force_ and fixed_torque_ per fixed group from force_ and torque_, lever arms from `centres`
  // (the bodies' centres at the same time).
  void sum_fixed_sets(const std::vector<Point>& centres);
  std::vector<Point> fixed_force_;
  std::vector<Spin> fixed_torque_;
  std::vector<Point> rotating_report_centre_;  // sum_fixed_sets' scratch: a rotating set's centre
  std::vector<unsigned char> rotating_report_;
  // The grains' and the fluid's steps, timed (CoupledReport::grain_seconds, coupling_seconds).
  grains::StepReport step_grains(double dt);
  fluid::StepReport step_fluid(double dt);
  double grain_seconds_ = 0.0, fluid_seconds_ = 0.0;
  CoupledReport step_staggered(double dt);
  CoupledReport step_predictor_corrector(double dt);
  double max_divergence() const;
  // Gradients of the P1 basis functions of element e (rows: local vertex), computed once for the mesh
  // by the constructor.
  const std::array<Point, dim + 1>& basis_gradients(int e) const {
    return basis_gradients_[static_cast<std::size_t>(e)];
  }
  std::vector<std::array<Point, dim + 1>> basis_gradients_;

  grains::GrainSystem<dim>* grains_;
  fluid::Solver<dim>* fluid_;
  const mesh::Mesh<dim>* mesh_;
  CoupledParameters parameters_;
  mesh::PointLocator<dim> locator_;
  CentroidTransfer<dim> pcm_;                  // P1 weights at the centres: drag, and porosity by PCM
  std::unique_ptr<OverlapTransfer<dim>> ocm_;  // porosity by OCM (optional)

  // Per grain (particle).
  std::vector<Point> x_, v_;
  std::vector<Spin> omega_;  // the body's angular velocity
  std::vector<double> radius_, volume_, beta_;
  std::vector<Point> u_grain_, force_, pressure_force_;
  // The fluid's velocity at the start of the step (nodal), kept for the inertia of the fluid inside
  // resolved grains (force_step); empty when no grain is resolved or the fluid is steady.
  std::vector<double> u_nodal_start_;
  std::vector<Spin> torque_;
  // Resolved scale (file comment): law weight w, penalisation part of beta, and the beta of the
  // implicit factor (the law at the grain's eps weighted w, the law in clear fluid weighted 1 - w).
  std::vector<double> law_weight_, beta_resolved_, beta_stiff_, beta_law_part_;
  std::vector<char> inner_given_;  // this step's resolved grains given (1 + c_a) of their inner inertia (force_step)
  // Per resolved grain: the nodes of its penalisation and its part of gamma there [kg/(m^3 s)].
  std::vector<int> resolved_offsets_, resolved_node_;
  std::vector<double> resolved_gamma_;
  // Node shares s_gi of each grain (sum 1 inside the mesh) and the elements it overlaps with the
  // fraction of its volume in each (PCM: its centre's element, 1).
  std::vector<int> share_offsets_, share_node_, element_offsets_, element_id_;
  std::vector<double> share_, element_fraction_, thread_buffers_;
  // Predictor-corrector: the step's start state (positions, velocities, fluid fields at x^n) and the
  // grains' saved state.
  std::vector<Point> x_start_, v_start_, u_start_, pressure_force_start_;
  std::vector<Spin> omega_start_;
  std::string grains_start_;
  // Nodal.
  std::vector<double> eps_, phi_v_, gamma_, beta_v_, drag_velocity_, kappa_;
  std::vector<double> element_size_;     // per grain: local element size h
  std::vector<double> kappa_grain_;      // per grain: V_g^2 theta dt / (m (1 + theta a)) of the body
  std::vector<double> implicit_factor_;  // per body: beta dt / m
  // Shell-sampled drag (file comment): per grain its shell's node weights (none: default model), the
  // explicit part E of its force, and scratch (own solid fraction per node, drag velocities).
  std::vector<int> shell_offsets_, shell_node_, shell_element_;
  std::vector<double> shell_weight_, shell_radius_, own_fraction_;
  std::vector<double> shell_blend_;  // per grain: the shell law's weight sigma (0: the default model)
  // The total-force blend (file comment; off, total_force_blend = false: sigma_T is 0 for every grain):
  // per grain its weight sigma_T (0: not in it; shell_blend_ is 0 there and the default model has its
  // full weight), the weight reported (shell_law_weight), the law part of the default model's beta and
  // the velocity at the grain (its drag at u^n), the shell's pressure force.
  std::vector<double> shell_target_, shell_sigma_, default_law_beta_;
  std::vector<std::string> fixed_set_names_;  // set_fixed_set_names
  // fixed group `group`'s name for messages: set_fixed_set_names' entry, or "fixed group <group>"
  std::string fixed_set_name(int group) const {
    const auto k = static_cast<std::size_t>(group);
    return k < fixed_set_names_.size() && !fixed_set_names_[k].empty() ? fixed_set_names_[k]
                                                                       : "fixed group " + std::to_string(group);
  }
  // The total-force blend's share mu in the d/h ramps (1 where sigma_scale = 1, falling to 0 inside the
  // ramps, where the linear blend takes the rest) and that linear blend's shell weight (1 - mu) sigma_lin.
  std::vector<double> shell_mix_, shell_linear_;
  std::vector<Point> default_ug_, shell_pressure_;
  std::vector<Point> shell_explicit_, drag_solid_velocity_;
  // Dense-bed smoothing: per grain its dense weight and kernel width; the elements of the diffusion
  // with their stiffness matrices D_e int grad N_a . grad N_b ((dim + 1)^2 each, D_e = sigma_e^2 / 2)
  // and their nodes, its explicit steps, scratch.
  std::vector<double> dense_weight_, smoothing_width_, smoothing_coefficient_, node_width_, node_weight_;
  std::vector<int> smoothing_element_, smoothing_node_;
  std::vector<char> boundary_node_;  // nodes of a wall or velocity condition (build_smoothing)
  // Periodic wrap of the smoothing: each node's representative (itself, or the node it is a periodic
  // image of: fluid::Solver::periodic_sources), the images, and each representative's volume (its
  // own and its images' lumped volumes: the node of the periodic mesh). Empty without periodic pairs.
  std::vector<int> smoothing_rep_, smoothing_images_, smoothing_image_reps_;
  std::vector<double> smoothing_volume_;
  bool smoothing_periodic_known_ = false;
  // The translations of the periodic box onto its images (every +-1 combination of its periods, 0
  // left out), for the dense test's neighbours across periodic faces. Empty without periodic pairs.
  std::vector<Point> periodic_shifts_;
  void find_periodic_pairs();
  // The periods of an axis-aligned periodic box (find_periodic_pairs: each basis translation along one
  // axis, as long as the box there; 0 along an axis that is not periodic), and whether the mesh is one
  // (else from_grain tries every translation); the smallest period's length (0 without pairs).
  Point box_period_ = Point::Zero();
  bool box_wrap_ = false;
  double smallest_period_ = 0.0;
  // x_i - x_g for node i and grain g, from the grain's nearest periodic image (periodic transfer: its
  // shares reach the nodes across a periodic face; a grain wider than the smallest period, which
  // overlaps its own image, is refused, check_periodic_sizes): in an axis-aligned periodic box a per-component wrap.
  Point from_grain(std::size_t g, int node) const;
  void check_periodic_sizes() const;
  int smoothing_steps_ = 0;
  mutable std::vector<double> smoothing_scratch_;
  std::vector<double> u_smoothed_;
  // exact_momentum (file comment): the bodies' velocities before the grain step, and the nodal impulse
  // and fluid mass int rho eps N_i of the correction.
  void give_backward_euler_impulse(double dt);
  std::vector<Point> body_velocity_start_;
  std::vector<Spin> body_omega_start_;
  std::vector<double> correction_impulse_, fluid_node_mass_, nodal_pressure_gradient_;
  std::vector<Point> wheel_dv_;  // per fixed group: a wheel's centre velocity change along its free axes
  // Per body its centre at the step's start (give_backward_euler_impulse: a free cluster's arms r_q = x_q - x_b^n).
  std::vector<Point> body_position_start_;
  // Per body (hold_forces, free clusters with implicit drag): s = sum_q beta_q r_q and B = sum_q beta_q [r_q]x^T
  // [r_q]x over its grains (arms from its centre at the step's start).
  std::vector<Point> cluster_first_;
  std::vector<Eigen::Matrix<double, Dim<dim>::n_spin, Dim<dim>::n_spin>> cluster_stiffness_;
  // Per node (give_backward_euler_impulse): the kick's part that its velocity condition passed to the boundary
  // [N s], the number of its prescribed directions (fluid::Solver::velocity_constraint) and the node whose
  // velocity it follows (itself, or a periodic image's representative).
  std::vector<double> boundary_impulse_;
  std::vector<signed char> constraint_count_;
  std::vector<int> follow_node_;
  // Per-step scratch kept between steps (no allocation per step): per body the sums of hold_forces and
  // pressure_coupling_step, per grain the inner fluid's torque of force_step.
  std::vector<double> beta_body_, rotation_body_, added_mass_body_;
  std::vector<Spin> inner_torque_;
};

extern template class CoupledStepper<2>;
extern template class CoupledStepper<3>;

}  // namespace grainflow::coupling
