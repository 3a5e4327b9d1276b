# Parameters of the three transient tyre models (paper section 4): abs_gym.params.transient.
# SI units. `null` = derived from the tyre (.tir) file, as the comments say.
# "MF 6.1 reference set" below = the MF 6.1 parameter set of a 205/60R15 passenger-car tyre that
# Project Chrono's ChMFTire (BSD-3) uses as defaults ([STRUCTURAL], [INERTIA] sections).

# Contact-patch mass m_c of the contact mass model, eqs (24)-(25) [kg].
# Rationale (no published value for this lumped model was found): the tread and belt material in
# and next to the contact patch. The MF-Swift belt mass of the MF 6.1 reference set
# (BELT_MASS = 7 kg) over a circumference of 2 pi 0.344 m = 2.16 m puts 0.5 kg in a 0.15 m
# contact length; 1 kg includes the adjacent tread and sidewall that move with it. The response
# below ~50 Hz hardly depends on it (contact-mass mode ~ 90 Hz;
# tests/test_transient.py::test_contact_mass_insensitive_to_mc).
m_c: 1.0

# Carcass stiffnesses k_cx, k_cy [N/m]: null = LONGITUDINAL_STIFFNESS / LATERAL_STIFFNESS of the
# .tir file (mf_carcass_stiffness) where the file gives them. The PAC2002 sample has none (its
# reader fills MFeval's 3e5 / 1e5 N/m); then the carcass stiffness implied by the file's own
# relaxation lengths at FNOMIN is used, eqs (15), (18) inverted: k_cx = Kxk/sigma_kappa =
# 1.33e5 N/m, k_cy = |Kya|/sigma_alpha = 1.43e5 N/m for the sample, so that the contact mass model
# has the stretched string's low-frequency lag at the nominal load. MF 6.1 files: Cx(Fz), Cy(Fz)
# of mf_carcass_stiffness (with PCFX*/PCFY* load and pressure terms) at the current load, the
# carcass of their relaxation lengths sigma = Kxk/Cx, |Kya|/Cy (both k null; c null scales too).
k_cx: null
k_cy: null

# Carcass damping c_cx, c_cy [N s/m]: null = damp_residual * k_c.
c_cx: null
c_cy: null
# Stiffness-proportional damping [s]. Default since env -v2 (2026-12-24): 0.0045 s, TMeasy's
# estimate of a tyre's longitudinal carcass damping, d = xi sqrt(c m_tyre) with xi = 0.5 (Rill,
# Road Vehicle Dynamics, ch. "Tyre", as Project Chrono's TMeasy parameter estimate implements it),
# for a 10.8 kg 235/60 R16 tyre on the carcass below: sqrt(1.33e5 N/m x 10.8 kg) x 0.5 = 598 N s/m
# = 0.0045 s x 1.33e5 N/m (laterally 0.0045 s x 1.43e5 = 643 N s/m; the rule gives 621). The paper
# puts the contact mass's faster settling in the step test down to "additional damping in the
# carcass"; with 0.0045 s it settles before the modified string, the paper's order (docs/paper.md,
# "The step test and the contact mass's carcass damping"). The earlier default, 0.002 s
# (env -v1 and -v0, `--profile v1`), is MF-Swift's DAMP_RESIDUAL ("residual damping,
# proportional to stiffness") of the MF 6.1 reference set: 266 / 287 N s/m here.
damp_residual: 0.0045

# Contact relaxation length sigma_c of eqs (26)-(27) [m]: null = the half contact length a(Fz),
# "a small value such as half the contact length" (paper, after eq 27), at the current load:
# a = r0 (q_ra2 rho/r0 + q_ra1 sqrt(rho/r0)), rho = Fz/VERTICAL_STIFFNESS (MF 6.1 contact length,
# Besselink, Schmeitz & Pacejka 2010, Vehicle System Dynamics 48 suppl.).
sigma_c: null
# Q_RA1, Q_RA2 of that contact length. The PAC2002 sample file has none; these are the MF-Tyre 5.2
# empirical defaults a = r0 (Q_A2 Fz/Fz0 + Q_A1 sqrt(Fz/Fz0)), Q_A1 = cubic in
# y = log10(r0 Cz/Fz0), Q_A2 = 1.693 Q_A1^2 (as MFeval and ChMFTire implement them), rewritten in
# the MF 6.1 form for r0 = 0.344 m, Cz = 2.1e5 N/m, Fz0 = 4850 N (Q_A1 = 0.1735, Q_A2 = 0.0510).
# They reproduce MFeval's contact length '2a' of the sample tyre for Fz = 250..10000 N
# (tests/test_transient.py::test_contact_length_matches_mfeval); a = 0.077 m at Fz = 4850 N.
q_ra1: 0.6696
q_ra2: 0.7591

# eps_F of eqs (14), (17) [-]: small regularisation so that sigma* -> sigma0 at zero slip
# (Pacejka, Tire and Vehicle Dynamics, 3rd ed., ch. 7, non-linear transient model). Rationale for
# 0.05: below the slip of the force peak (~0.1-0.15), so sigma* falls as the force saturates,
# while sigma* stays near sigma0 in the linear range of the curve.
eps_f: 0.05

# Low-speed carcass damping of the string models (which have no carcass damper), faded in below
# v_low [m/s] with 0.5 (1 + cos(pi |U|/v_low)); v_low = VXLOW = 1 m/s of the PAC2002 sample file.
v_low: 1.0
# c_low = damp_vlow * carcass stiffness (Kxk/sigma_kappa0, |Kya|/sigma_alpha0) [s]: MF-Swift's
# DAMP_VLOW ("additional low speed damping, proportional to stiffness", 0.001 in the MF 6.1
# reference set).
damp_vlow: 0.001

# How the modified string's implicit eqs (17)/(20) and (14)/(19) are closed.
# "explicit": sigma* evaluated at the linear string's slip u1/sigma0 (one fixed-point pass);
# kappa'(u1) is monotone, every steady slip up to a locked wheel is reachable.
# "implicit": the exact fixed point sigma*(kappa') kappa' = u1 (Newton). Experimental: sigma* kappa'
# peaks past the force peak (kappa' ~ -0.4 on dry at 4000 N with eps_f 0.05), beyond it the fixed
# point is unstable, so a wheel held at deeper slip (or locked) never settles (the paper's "not
# numerically very stable"); in the ABS study it changes the distances by < 2.5 % (docs/paper.md);
# about 8x slower than "explicit".
# "kinematic": sigma* evaluated at the kinematic (input) slip of eqs (32)-(33) with its steady-state
# force, "the relaxation length varies with tyre slip" read as the current slip; at low speed a
# small slip velocity is a large slip, so sigma* shrinks and the wheel-tyre mode is damped by the
# contact: the modified string then behaves like the contact mass at low speed (docs/paper.md).
# Default since 2026-12-16 ("one plant", docs/paper.md): the paper's modified string "reduces the
# relaxation length at a higher level of slip"; with the explicit closure the modified string keeps
# the stretched string's low-speed oscillation (the first release's reading, profile v0).
sigma_star: kinematic
