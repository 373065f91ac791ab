/* The proposed controller `ftaqc` (src/blfquad/control/ftaqc.py), one control sample. Per channel i = 1..6
 * (x, y, z, phi, theta, psi), with x_{i,1} the position or angle and x_{i,2} its rate (Section 3; every departure
 * from the printed equations is in docs/derivation.md):
 *
 * 1. e_{i,1} = x_{i,1} - Xi_{i,d}; z_{i,1} = e_{i,1} - q_{i,1}                               (eqs. 18, 20)
 * 2. Phi_{i,1}, Phi_{i,1}-dot from the adjustable boundary, adjusted online on |z_{i,1}|       (eqs. 7-8)
 * 3. alpha_{i,1} = -k_{i,1} e_{i,1} + Xi_{i,d}-dot + z_{i,1} Phi_{i,1}-dot / Phi_{i,1}           (eq. 24)
 * 4. xi_i, xi_i-dot: the command filter's output and rate for the input alpha_{i,1}            (eq. 19)
 * 5. e_{i,2} = x_{i,2} - xi_i; z_{i,2} = e_{i,2} - q_{i,2}; Phi_{i,2} (not adjusted by default) (eqs. 18, 20)
 * 6. eta_i = z_{i,2} / (Phi_{i,2}^2 - z_{i,2}^2)                                               (eq. 38)
 * 7. Delta_i = k_{i,2} e_{i,2} + (Phi_{i,2}^2 - z_{i,2}^2) z_{i,1} / (Phi_{i,1}^2 - z_{i,1}^2) + k_{i,d} eta_i
 *              + W_i^T phi(X_i) + f_i^known - z_{i,2} Phi_{i,2}-dot / Phi_{i,2} - xi_i-dot          (eq. 31)
 *    with the cross term's sign corrected (+, not the printed -) and f^known = -g on the z channel;
 * 8. u_i = -eta_i Delta_i^2 / ((1 - kappa) sqrt(eta_i^2 Delta_i^2 + delta_i^2))                   (eq. 37)
 * 9. W_i adapted by the exact discrete solution of eq. 32; q_{i,1} by eq. 25 (exact for its linear part);
 *    q_{i,2}-dot = -k_{i,2} q_{i,2} (eq. 33 as resolved).
 *
 * The twin of the numba code: the same functions, the same operations in the same order, over the same flat
 * arrays (tests/test_embedded.py flies both and fails on any difference beyond 1e-9). */
#include "blfq_blocks.h"

/* Eq. 37: u = -eta Delta^2 / ((1 - kappa) sqrt(eta^2 Delta^2 + delta^2)); eta u <= 0 always. */
static real smoothed_control(real eta, real delta_i, real big_delta, real kappa)
{
    real ed = eta * big_delta;
    return -eta * big_delta * big_delta / ((RC(1.0) - kappa) * RSQRT(ed * ed + delta_i * delta_i));
}

/* Step 2: (Phi_{i,1}, Phi_{i,1}-dot) of the adjustable boundary (eqs. 7-8), scaled per channel; eq. 8 decides on
 * |z_{i,1}| + z1_margin. */
static void first_barrier(int i, real t, real z1, real z1_margin, const real *cp, real *cs, real *phi1,
                          real *phi1d)
{
    real sc1 = cp[H_BSCALE1 + i];
    real phi, phid;
    boundary_step_at(t, (RFABS(z1) + z1_margin) / sc1, cp + H_BND1, cs + S_BND1 + i * BS_SIZE, &phi, &phid);
    *phi1 = phi * sc1; *phi1d = phid * sc1;
}

/* Step 5's (Phi_{i,2}, Phi_{i,2}-dot), scaled per channel (shared by the channels while it never adjusts). */
static void second_barrier(int i, real t, real z2, const real *cp, real *cs, real *phi2, real *phi2d)
{
    real sc2 = cp[H_BSCALE2 + i];
    real phi, phid;
    boundary_step_shared(t, RFABS(z2) / sc2, cp + H_BND2, cs + S_BND2 + i * BS_SIZE, cs + S_BND2_MEMO, &phi, &phid);
    *phi2 = phi * sc2; *phi2d = phid * sc2;
}

/* W_i^T phi(X_i) at X_i = (e_{i,1}, x_{i,2}) (eqs. 14-15, 28) and the eq. 32 update of W_i; 0 with the term off. */
static real rbf_estimate(int i, real e1, real x2, real eta, const real *cp, real *cs)
{
    if (cp[F_RBF] == RC(0.0)) return RC(0.0);
    int n = (int)cp[F_NRBF];
    int o_w = G_W + i * MAX_NODES;
    real width = cp[F_WIDTH], step = cp[F_RSTEP], decay = cp[F_EW + i], gamma = cp[F_GAMMA + i];
    return rbf_fused(cp, cs, n, e1, x2, F_CENTRES, width, step, F_RMULT, F_RCONST, o_w, eta, decay, gamma,
                     (int)cp[F_RMMAX], G_POW);
}

/* What channel_law hands eq. 37 and channel_update. */
typedef struct {
    real eta, big_delta, phi2, alpha, xi, q1, q2;
} blfq_channel;

/* Steps 1-7 on channel i, track = (x_{i,1}, x_{i,2}, Xi_{i,d}, Xi_{i,d}-dot, f_i^known): logs z, Phi and xi into
 * out and adapts W_i (eq. 32). */
static blfq_channel channel_law(int i, real t, const real *track, const real *cp, real *cs, real *out,
                                real z1_margin)
{
    blfq_channel r;
    real x1 = track[0], x2 = track[1], xd = track[2], xd_dot = track[3], f_known = track[4];
    real q1 = cs[G_Q1 + i], q2 = cs[G_Q2 + i];
    real e1 = x1 - xd; /* step 1 (eqs. 18, 20) */
    real z1 = e1 - q1;
    real phi1, phi1d;
    first_barrier(i, t, z1, z1_margin, cp, cs, &phi1, &phi1d); /* step 2 */
    real alpha = -cp[F_K1 + i] * e1 + xd_dot + z1 * phi1d / phi1; /* step 3 (eq. 24) */
    real xi, xi_dot;
    filter_output_at(alpha, cs + G_FS + i * FS_SIZE, &xi, &xi_dot); /* step 4 (eq. 19) */
    real e2 = x2 - xi; /* step 5 */
    real z2 = e2 - q2;
    real phi2, phi2d;
    second_barrier(i, t, z2, cp, cs, &phi2, &phi2d);
#ifdef BLFQ_FLOAT32
    /* single precision: Phi^2 - z^2 as (Phi - |z|)(Phi + |z|), the same number without the cancellation of two
     * squares near the barrier (relative error a few ulps at any margin, where the difference of squares loses
     * eps / (2 margin)); float64 keeps the numba code's form, operation for operation */
    real az1 = RFABS(z1), az2 = RFABS(z2);
    real d1 = PYMAX((phi1 - az1) * (phi1 + az1), cp[F_BEPS] * phi1 * phi1);
    real d2 = PYMAX((phi2 - az2) * (phi2 + az2), cp[F_BEPS] * phi2 * phi2);
#else
    real d1 = PYMAX(phi1 * phi1 - z1 * z1, cp[F_BEPS] * phi1 * phi1);
    real d2 = PYMAX(phi2 * phi2 - z2 * z2, cp[F_BEPS] * phi2 * phi2);
#endif
    real eta = z2 / d2; /* step 6 (eq. 38) */
    real west = rbf_estimate(i, e1, x2, eta, cp, cs);
    /* step 7: intermediate law (eq. 31, corrected cross term) */
    real k2 = cp[F_K2 + i], kd = cp[F_KD + i];
    real big_delta = k2 * e2 + cp[F_SIGN] * d2 * z1 / d1 + kd * eta + west + f_known - z2 * phi2d / phi2 - xi_dot;
    out[OUT_Z1 + i] = z1;
    out[OUT_Z2 + i] = z2;
    out[OUT_XI + i] = xi;
    out[OUT_PHI1 + i] = phi1;
    out[OUT_PHI2 + i] = phi2;
    r.eta = eta; r.big_delta = big_delta; r.phi2 = phi2; r.alpha = alpha; r.xi = xi; r.q1 = q1; r.q2 = q2;
    return r;
}

/* Step 9 for the next sample: q_{i,1} by eq. 25, q_{i,2} by eq. 33 as resolved, the command filter advanced. */
static void channel_update(int i, real alpha, real xi, real q1, real q2, const real *cp, real *cs)
{
    if (cp[F_COMP] != RC(0.0)) {
        real a1 = cp[F_EK1 + i], k1 = cp[F_K1 + i];
        cs[G_Q1 + i] = a1 * q1 + (RC(1.0) - a1) / k1 * (q2 + xi - alpha);
        cs[G_Q2 + i] = cp[F_EK2 + i] * q2;
    }
    filter_advance_at(alpha, cp + F_FP + i * FP_SIZE, cs + G_FS + i * FS_SIZE);
}

/* One channel (steps 1-9); returns u_i (eq. 37 with the constant delta_i of Table 2) before quantization. */
static real ftaqc_channel(int i, real t, const real *track, const real *cp, real *cs, real *out)
{
    blfq_channel c = channel_law(i, t, track, cp, cs, out, RC(0.0));
    real u = smoothed_control(c.eta, cp[F_DELTA + i], c.big_delta, cp[F_KAPPA]); /* step 8 (eqs. 37-38) */
    channel_update(i, c.alpha, c.xi, c.q1, c.q2, cp, cs);
    return u;
}

/* One control sample of ftaqc: position channels, extraction, attitude channels, rotor commands. */
void blfq_ftaqc_step(real t, const real *meas, const real *ref, const real *cp, real *cs, real *out)
{
    real g_ff = cp[F_GRAV] != RC(0.0) ? -cp[H_G] : RC(0.0);
    real tx[5] = {meas[X_X], meas[X_VX], ref[REF_X], ref[REF_VX], RC(0.0)};
    real ux = ftaqc_channel(0, t, tx, cp, cs, out);
    real ty[5] = {meas[X_Y], meas[X_VY], ref[REF_Y], ref[REF_VY], RC(0.0)};
    real uy = ftaqc_channel(1, t, ty, cp, cs, out);
    real tz[5] = {meas[X_Z], meas[X_VZ], ref[REF_Z], ref[REF_VZ], g_ff};
    real uz = ftaqc_channel(2, t, tz, cp, cs, out);
    real r[6];
    real u1 = position_stage(ux, uy, uz, ref[REF_PSI], cp, cs, out, r);
    real tphi[5] = {meas[X_PHI], meas[X_PHI_DOT], r[0], r[2], RC(0.0)};
    real u4 = ftaqc_channel(3, t, tphi, cp, cs, out);
    real tth[5] = {meas[X_THETA], meas[X_THETA_DOT], r[1], r[3], RC(0.0)};
    real u5 = ftaqc_channel(4, t, tth, cp, cs, out);
    real tpsi[5] = {meas[X_PSI], meas[X_PSI_DOT], ref[REF_PSI], ref[REF_PSI_DOT], RC(0.0)};
    real u6 = ftaqc_channel(5, t, tpsi, cp, cs, out);
    attitude_stage(u1, u4, u5, u6, cp, cs, out);
}
