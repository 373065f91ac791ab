/* `ftaqc-lag` (src/blfquad/control/ftaqc_lag.py): the proposed scheme with the actuator and the sensing delay inside
 * the design. Everything of ftaqc is kept and reused (its channel law, boundaries, RBF, filters, compensation,
 * quantizer and eqs. 49-51: blfq_ftaqc.c, included); ftaqc-lag adds (the module docstring gives each in full):
 *
 * 1. a third backstepping step on the actuator: v through a command filter (xi_3, xi_3-dot), a first-order model a
 *    of the delivered input (tau_n a' = Q(u) - a), z_3 = a - xi_3 and the lead u = a + tau_n (xi_3-dot - k_3 z_3);
 * 2. compensation in the eq. 25 pattern: q_2' = -k_2 q_2 + (xi_3 - v);
 * 3. a predictor for the known sensing delay on the position channels;
 * 4. delta_i = min(Delta_i^2 / ((1 - kappa) omega_i Phi_{i,2}^2), delta_max) where rate_bandwidth is set;
 * 5. Phi_{i,2} sized for the lag (packed: the scales of H_BSCALE2);
 * 6. a start-up governor: the position channels track x_d(t) + o(t), o a quintic from the vehicle's offset;
 * 7. a sampled-data floor on delta_i (kh_max); 8. rotor allocation within the limits (control/allocation.py);
 * 9. a certainty-equivalent eq. 37 (u = -(Delta + b) + kappa u_37) with a bias estimate;
 * 10. a floor on the barrier denominators (packed as F_BEPS);
 * 11. the tilt against the model's vertical acceleration: u_1, u_2 scaled by an estimate of m / m_n (mass_ratio_s);
 * 12. Farrell's magnitude- and rate-limited command filter on the actuator (actuator_limits).
 *
 * The twin of the numba code, as blfq_ftaqc.c is (tests/test_embedded.py). */
#include "blfq_ftaqc.c"

/* Item 4: delta_i = min(Delta^2 / ((1 - kappa) w Phi_2^2), delta_max), floored at 1e-12. */
static real sized_delta(real big_delta, real w, real phi2, real kappa, real delta_max)
{
    real d = big_delta * big_delta / ((RC(1.0) - kappa) * w * phi2 * phi2);
    return PYMAX(PYMIN(d, delta_max), RC(1e-12));
}

/* Item 7: the smallest delta_i for which eq. 37 is a stable sampled-data loop at the control step h. */
static real sampled_floor(real big_delta, real z2, real phi2, real kappa, real h, real kh_max)
{
#ifdef BLFQ_FLOAT32
    real az2 = RFABS(z2); /* the factored form in single precision, as channel_law's */
    real d2 = PYMAX((phi2 - az2) * (phi2 + az2), BARRIER_EPS * phi2 * phi2);
#else
    real d2 = PYMAX(phi2 * phi2 - z2 * z2, BARRIER_EPS * phi2 * phi2);
#endif
    real slope = (phi2 * phi2 + z2 * z2) / (d2 * d2);
    return big_delta * big_delta * h * slope / ((RC(1.0) - kappa) * kh_max);
}

/* Item 9: u = -Delta + kappa u_37. */
static real certainty_control(real big_delta, real u37, real kappa)
{
    return -big_delta + kappa * u37;
}

/* ftaqc's channel with eq. 37's delta_i sized by items 4 and 7 and item 9's law; returns v_i. */
static real lag_channel(int i, real t, const real *track, const real *cp, real *cs, real *out, real z1_margin)
{
    blfq_channel c = channel_law(i, t, track, cp, cs, out, z1_margin);
    real delta_i = cp[F_DELTA + i];
    real w = cp[A_WRATE + i];
    if (w > RC(0.0)) delta_i = sized_delta(c.big_delta, w, c.phi2, cp[F_KAPPA], cp[A_DMAX + i]);
    if (cp[A_KHMAX] > RC(0.0))
        delta_i = PYMAX(delta_i, sampled_floor(c.big_delta, out[OUT_Z2 + i], c.phi2, cp[F_KAPPA], cp[H_DT],
                                               cp[A_KHMAX]));
    real kappa = cp[F_KAPPA];
    real u = smoothed_control(c.eta, delta_i, c.big_delta, kappa);
    if (cp[A_LAW + i] != RC(0.0)) {
        real b = cs[B_BIAS + i];
        u = certainty_control(c.big_delta + b, u, kappa);
        b += cp[H_DT] * cp[A_BGAIN + i] * c.eta;
        cs[B_BIAS + i] = PYMIN(PYMAX(b, -cp[A_BMAX + i]), cp[A_BMAX + i]);
    }
    channel_update(i, c.alpha, c.xi, c.q1, c.q2, cp, cs);
    return u;
}

/* Item 3: position and velocity carried over the assumed delay with the commanded accelerations of the last n_D
 * samples (oldest first, trapezoidal in position). */
static void predict(const real *meas, const real *cp, real *cs)
{
    for (int j = 0; j < 3; j++) {
        cs[B_PM_POS + j] = meas[X_X + j];
        cs[B_PM_VEL + j] = meas[X_VX + j];
    }
    int n = (int)cp[A_ND];
    if (n == 0) return;
    int head = (int)cs[B_HEAD];
    real h = cp[H_DT];
    for (int m = n; m > 0; m--) {
        int slot = ((head - m) % MAX_DELAY_STEPS + MAX_DELAY_STEPS) % MAX_DELAY_STEPS; /* Python's modulo */
        int o = B_RING + 3 * slot;
        for (int j = 0; j < 3; j++) {
            real a = cs[o + j];
            cs[B_PM_POS + j] += h * (cs[B_PM_VEL + j] + RC(0.5) * h * a);
            cs[B_PM_VEL + j] += h * a;
        }
    }
}

/* Store this sample's commanded acceleration for the predictor (the thrust model along the body z axis - g). */
static void push_acceleration(real bx, real by, real bz, const real *cp, real *cs, const real *out)
{
    if (cp[A_ND] == RC(0.0)) return;
    real u1 = cp[A_TAUN] != RC(0.0) ? cs[B_A] : out[OUT_U];
    int head = (int)cs[B_HEAD];
    int o = B_RING + 3 * head;
    cs[o] = u1 * bx;
    cs[o + 1] = u1 * by;
    cs[o + 2] = u1 * bz - cp[H_G];
    cs[B_HEAD] = (real)((head + 1) % MAX_DELAY_STEPS);
}

/* Item 12: one step of the magnitude- and rate-limited second-order filter of command-filtered backstepping
 * (Farrell, Polycarpou, Sharma and Dong, IEEE TAC 2009), xi'' = 2 zeta w (S_R(w / (2 zeta) (S_M(v) - xi)) - xi'):
 * the rate command r = S_R(...) held over the step, the rate state's first-order lag updated exactly and xi
 * integrated with it. */
static void limited_filter_advance(int k, real v, const real *cp, real *cs, int o_fs)
{
    int o = A_FP + k * FP_SIZE;
    real wn = cp[o + FP_WN], damping = cp[o + FP_DAMPING];
    real vm = PYMIN(PYMAX(v, cp[A_FLO + k]), cp[A_FHI + k]);
    real xi = cs[o_fs + FS_XI], xd = cs[o_fs + FS_XIDOT];
    real rate = cp[A_FRATE + k];
    real r = PYMIN(PYMAX(RC(0.5) * wn / damping * (vm - xi), -rate), rate);
    real dec = cp[A_FDEC];
    cs[o_fs + FS_XI] = xi + r * cp[H_DT] + (xd - r) * (RC(1.0) - dec) / (RC(2.0) * damping * wn);
    cs[o_fs + FS_XIDOT] = r + (xd - r) * dec;
}

/* Item 1 on input k (0: U_1, 1..3: u_4..u_6): u, and xi_3 - v into *dq. Advances the actuator filter (item 12's
 * limited one where it is on). */
static real actuator_lead(int k, real v, const real *cp, real *cs, real *dq)
{
    if (cp[A_TAUN] == RC(0.0)) {
        *dq = RC(0.0);
        return v;
    }
    int o_fs = B_FS + k * FS_SIZE;
    real xi3, xi3_dot;
    filter_output_at(v, cs + o_fs, &xi3, &xi3_dot);
    real z3 = cs[B_A + k] - xi3;
    real u = cs[B_A + k] + cp[A_TAUN] * (xi3_dot - cp[A_K3] * z3);
    if (cp[A_FLIM] != RC(0.0)) {
        limited_filter_advance(k, v, cp, cs, o_fs);
    } else {
        filter_advance_at(v, cp + A_FP + k * FP_SIZE, cs + o_fs);
    }
    *dq = xi3 - v;
    return u;
}

/* Eq. 2 with the vehicle at p: rotor forces -> (U_1..U_4) (plant/mixing.py inputs_of_forces). */
static void inputs_of_forces(real f1, real f2, real f3, real f4, const real *p, real *u)
{
    real tau = p[P_B] / p[P_K];
    u[0] = (f1 + f2 + f3 + f4) / p[P_M];
    u[1] = p[P_L] * (f1 + f2 - f3 - f4) / p[P_JXX];
    u[2] = p[P_L] * (f1 - f2 - f3 + f4) / p[P_JYY];
    u[3] = tau * (f1 - f2 + f3 - f4) / p[P_JZZ];
}

/* Advance the models a of the delivered inputs towards what was transmitted, optionally clipped rotor by rotor to
 * the nominal limits (exact ZOH of the first-order model). */
static void update_actuator_model(const real *cp, real *cs, const real *out)
{
    if (cp[A_TAUN] == RC(0.0)) return;
    real u[4] = {out[OUT_U], out[OUT_U + 1], out[OUT_U + 2], out[OUT_U + 3]};
    if (cp[A_SATM] != RC(0.0)) {
        const real *v = cp + H_VEH;
        real m = v[P_M], arm = v[P_L], jx = v[P_JXX], jy = v[P_JYY], jz = v[P_JZZ];
        real ratio = v[P_B] / v[P_K];
        real s = m * u[0], a = jx * u[1] / arm, b = jy * u[2] / arm, c = jz * u[3] / ratio;
        real fmin = v[P_FMIN], fmax = v[P_FMAX];
        real f1 = PYMIN(PYMAX(RC(0.25) * (s + a + b + c), fmin), fmax);
        real f2 = PYMIN(PYMAX(RC(0.25) * (s + a - b - c), fmin), fmax);
        real f3 = PYMIN(PYMAX(RC(0.25) * (s - a - b + c), fmin), fmax);
        real f4 = PYMIN(PYMAX(RC(0.25) * (s - a + b - c), fmin), fmax);
        inputs_of_forces(f1, f2, f3, f4, v, u);
    }
    real ea = cp[A_EA];
    for (int k = 0; k < 4; k++) cs[B_A + k] = u[k] + (cs[B_A + k] - u[k]) * ea;
}

/* The signs of (roll, pitch, yaw) torque in rotor j's force (control/allocation.py SIGNS). */
static const real BLFQ_SIGNS[4][3] = {
    {RC(1.0), RC(1.0), RC(1.0)}, {RC(1.0), -RC(1.0), -RC(1.0)}, {-RC(1.0), -RC(1.0), RC(1.0)},
    {-RC(1.0), RC(1.0), -RC(1.0)},
};

/* The largest scale <= lam of part that keeps base + scale * part in [fmin, fmax]. */
static real largest_scale(real base, real part, real lam, real fmin, real fmax)
{
    if (base + lam * part > fmax && part > RC(0.0)) {
        lam = PYMIN(lam, (fmax - base) / part);
    } else if (base + lam * part < fmin && part < RC(0.0)) {
        lam = PYMIN(lam, (fmin - base) / part);
    }
    return PYMAX(lam, RC(0.0));
}

/* control/allocation.py allocate: feasible U' for the vehicle p (roll and pitch, then the thrust, then yaw);
 * the rotor forces into f[0..3]. */
static void allocate(const real *u, const real *p, real *f, real *n)
{
    real m = p[P_M], arm = p[P_L], jx = p[P_JXX], jy = p[P_JYY], jz = p[P_JZZ];
    real ratio = p[P_B] / p[P_K];
    real fmin = p[P_FMIN], fmax = p[P_FMAX];
    real ra = RC(0.25) * jx * u[1] / arm, rb = RC(0.25) * jy * u[2] / arm, rc = RC(0.25) * jz * u[3] / ratio;
    real lo = (real)INFINITY, hi = -(real)INFINITY;
    for (int j = 0; j < 4; j++) {
        real t = BLFQ_SIGNS[j][0] * ra + BLFQ_SIGNS[j][1] * rb;
        lo = PYMIN(lo, t);
        hi = PYMAX(hi, t);
    }
    real lam_rp = RC(1.0);
    if (hi - lo > fmax - fmin) lam_rp = (fmax - fmin) / (hi - lo);
    lo = lam_rp * lo;
    hi = lam_rp * hi;
    real lo_y = (real)INFINITY, hi_y = -(real)INFINITY;
    for (int j = 0; j < 4; j++) {
        real t = lam_rp * (BLFQ_SIGNS[j][0] * ra + BLFQ_SIGNS[j][1] * rb) + BLFQ_SIGNS[j][2] * rc;
        lo_y = PYMIN(lo_y, t);
        hi_y = PYMAX(hi_y, t);
    }
    real want = RC(0.25) * m * u[0];
    real base;
    if (hi_y - lo_y <= fmax - fmin) {
        base = PYMIN(PYMAX(want, fmin - lo_y), fmax - hi_y);
    } else {
        base = PYMIN(PYMAX(want, fmin - lo), fmax - hi);
    }
    real lam_y = RC(1.0);
    for (int j = 0; j < 4; j++)
        lam_y = largest_scale(base + lam_rp * (BLFQ_SIGNS[j][0] * ra + BLFQ_SIGNS[j][1] * rb),
                              BLFQ_SIGNS[j][2] * rc, lam_y, fmin, fmax);
    for (int j = 0; j < 4; j++) {
        real fj = base + lam_rp * (BLFQ_SIGNS[j][0] * ra + BLFQ_SIGNS[j][1] * rb) + lam_y * BLFQ_SIGNS[j][2] * rc;
        f[j] = PYMIN(PYMAX(fj, fmin), fmax);
    }
    n[0] = RC(4.0) * base / m;
    n[1] = lam_rp * u[1];
    n[2] = lam_rp * u[2];
    n[3] = lam_y * u[3];
}

/* Item 2: add the input dq to q_{i,2}' = -k_2 q_2 + dq (exact ZOH after channel_update's decay). */
static void compensate_q2(int i, real dq, const real *cp, real *cs)
{
    if (cp[A_Q2C] != RC(0.0) && cp[F_COMP] != RC(0.0)) cs[G_Q2 + i] += (RC(1.0) - cp[F_EK2 + i]) / cp[F_K2 + i] * dq;
}

/* Item 8: the sent U_1..U_4 made feasible for the nominal rotors; what was not delivered enters q_2. */
static void allocate_sent(real bx, real by, real bz, const real *cp, real *cs, real *out)
{
    real u[4] = {out[OUT_U], out[OUT_U + 1], out[OUT_U + 2], out[OUT_U + 3]};
    real n[4];
    allocate(u, cp + H_VEH, out + OUT_F, n);
    for (int k = 0; k < 4; k++) out[OUT_U + k] = n[k];
    real d1 = n[0] - u[0];
    compensate_q2(0, d1 * bx, cp, cs);
    compensate_q2(1, d1 * by, cp, cs);
    compensate_q2(2, d1 * bz, cp, cs);
    compensate_q2(3, n[1] - u[1], cp, cs);
    compensate_q2(4, n[2] - u[2], cp, cs);
    compensate_q2(5, n[3] - u[3], cp, cs);
}

/* Item 6 at the first sample: the governor's quintic from the vehicle's offset, T_g within [T_min, T_max]. */
static void governor_init(real *cs, const real *ref, const real *cp)
{
    real ag = cp[A_AG];
    real tg = cp[A_TMIN];
    for (int j = 0; j < 3; j++) {
        real dp = cs[B_PM_POS + j] - ref[REF_X + j], dv = cs[B_PM_VEL + j] - ref[REF_VX + j];
        tg = PYMAX(PYMAX(tg, GOV_KV * RFABS(dv) / ag), RSQRT(GOV_KP * RFABS(dp) / ag));
    }
    tg = PYMIN(tg, cp[A_TMAX]);
    cs[B_TG] = tg;
    for (int j = 0; j < 3; j++) {
        real a0 = cs[B_PM_POS + j] - ref[REF_X + j];
        real dv = cs[B_PM_VEL + j] - ref[REF_VX + j];
        real a1 = RC(3.0) * a0 + dv * tg;
        real a2 = RC(6.0) * a0 + RC(3.0) * dv * tg - RC(0.5) * ref[REF_AX + j] * tg * tg;
        int o = B_GOV + 6 * j;
        cs[o] = a0;
        cs[o + 1] = a1 - RC(3.0) * a0;
        cs[o + 2] = a2 - RC(3.0) * a1 + RC(3.0) * a0;
        cs[o + 3] = -RC(3.0) * a2 + RC(3.0) * a1 - a0;
        cs[o + 4] = RC(3.0) * a2 - a1;
        cs[o + 5] = -a2;
    }
}

/* (o_j(t), o_j'(t)) of the start-up governor; zero from T_g on. */
static void governor_offset(int j, real t, const real *cs, real *val_o, real *der_o)
{
    real tg = cs[B_TG];
    if (t >= tg) {
        *val_o = RC(0.0); *der_o = RC(0.0);
        return;
    }
    real s = t / tg;
    int o = B_GOV + 6 * j;
    real val = cs[o + 5];
    real der = RC(5.0) * cs[o + 5];
    for (int k = 4; k > -1; k--) {
        val = val * s + cs[o + k];
        if (k >= 1) der = der * s + (real)k * cs[o + k];
    }
    *val_o = val; *der_o = der / tg;
}

/* One control sample of ftaqc-lag (items 1-10 around ftaqc's channel law). */
void blfq_ftaqc_lag_step(real t, const real *meas, const real *ref, const real *cp, real *cs, real *out)
{
    if (cs[B_INIT] == RC(0.0)) { /* the thrust model starts at hover, as the plant does */
        cs[B_A] = cp[H_G];
        cs[B_RHAT] = RC(1.0); /* item 11: the nominal mass until u_3 says otherwise */
        cs[B_INIT] = RC(1.0);
    }
    predict(meas, cp, cs);
    if (cp[A_AG] > RC(0.0) && t == RC(0.0)) governor_init(cs, ref, cp);
    real g_ff = cp[F_GRAV] != RC(0.0) ? -cp[H_G] : RC(0.0);
    real ox = RC(0.0), oxd = RC(0.0), oy = RC(0.0), oyd = RC(0.0), oz = RC(0.0), ozd = RC(0.0);
    if (cp[A_AG] > RC(0.0)) {
        governor_offset(0, t, cs, &ox, &oxd);
        governor_offset(1, t, cs, &oy, &oyd);
        governor_offset(2, t, cs, &oz, &ozd);
    }
    real px = cs[B_PM_POS], py = cs[B_PM_POS + 1], pz = cs[B_PM_POS + 2]; /* the predicted position, velocity */
    real vx = cs[B_PM_VEL], vy = cs[B_PM_VEL + 1], vz = cs[B_PM_VEL + 2];
    real tx[5] = {px, vx, ref[REF_X] + ox, ref[REF_VX] + oxd, RC(0.0)};
    real ux = lag_channel(0, t, tx, cp, cs, out, RFABS(ox));
    real ty[5] = {py, vy, ref[REF_Y] + oy, ref[REF_VY] + oyd, RC(0.0)};
    real uy = lag_channel(1, t, ty, cp, cs, out, RFABS(oy));
    real tz[5] = {pz, vz, ref[REF_Z] + oz, ref[REF_VZ] + ozd, g_ff};
    real uz = lag_channel(2, t, tz, cp, cs, out, RFABS(oz));
    if (cp[A_MRATIO_ON] != RC(0.0)) { /* item 11: u_1, u_2 scaled by r = min(1, u_3 / (g + z_d'')), eqs. 49-50 */
        real rr = PYMAX(uz, cp[H_U3MIN]) / PYMAX(cp[H_G] + ref[REF_AZ], cp[H_U3MIN]);
        cs[B_RHAT] += cp[A_MRATIO_A] * (PYMIN(PYMAX(rr, RC(0.5)), RC(1.0)) - cs[B_RHAT]); /* never above eq. 49's */
        ux = ux * cs[B_RHAT];
        uy = uy * cs[B_RHAT];
    }
    real r[6];
    real v1 = position_stage(ux, uy, uz, ref[REF_PSI], cp, cs, out, r);
    real roll[5] = {meas[X_PHI], meas[X_PHI_DOT], r[0], r[2], RC(0.0)};
    real pitch[5] = {meas[X_THETA], meas[X_THETA_DOT], r[1], r[3], RC(0.0)};
    real yaw[5] = {meas[X_PSI], meas[X_PSI_DOT], ref[REF_PSI], ref[REF_PSI_DOT], RC(0.0)};
    real v4 = lag_channel(3, t, roll, cp, cs, out, RC(0.0));
    real v5 = lag_channel(4, t, pitch, cp, cs, out, RC(0.0));
    real v6 = lag_channel(5, t, yaw, cp, cs, out, RC(0.0));
    real d1, d4, d5, d6;
    real u1 = actuator_lead(0, v1, cp, cs, &d1);
    u1 = PYMIN(PYMAX(u1, cp[H_U1MIN]), cp[H_U1MAX]);
    real u4 = actuator_lead(1, v4, cp, cs, &d4);
    real u5 = actuator_lead(2, v5, cp, cs, &d5);
    real u6 = actuator_lead(3, v6, cp, cs, &d6);
    /* the body z axis in the world frame from the measured ZYX angles (eq. 1's translational rows) */
    real phi = meas[X_PHI], theta = meas[X_THETA], psi = meas[X_PSI];
    real cf = RCOS(phi), sf = RSIN(phi), ct = RCOS(theta), st = RSIN(theta), cps = RCOS(psi), sps = RSIN(psi);
    real bx = cf * st * cps + sf * sps, by = cf * st * sps - sf * cps, bz = cf * ct;
    compensate_q2(0, d1 * bx, cp, cs); /* the thrust filter acts on x, y, z along the body z axis */
    compensate_q2(1, d1 * by, cp, cs);
    compensate_q2(2, d1 * bz, cp, cs);
    compensate_q2(3, d4, cp, cs);
    compensate_q2(4, d5, cp, cs);
    compensate_q2(5, d6, cp, cs);
    attitude_stage(u1, u4, u5, u6, cp, cs, out);
    if (cp[A_ALLOC] != RC(0.0)) allocate_sent(bx, by, bz, cp, cs, out);
    push_acceleration(bx, by, bz, cp, cs, out);
    update_actuator_model(cp, cs, out);
}
