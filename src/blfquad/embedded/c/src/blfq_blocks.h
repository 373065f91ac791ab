/* The blocks every built-in cascade controller shares, as static functions for one translation unit each: the
 * boundary Phi(t) (eqs. 7-9, control/boundary.py), the hysteretic quantizer (eqs. 4-5, control/quantizer.py), the
 * command filter (eq. 19, control/command_filter.py), the RBF block (eqs. 15, 28, 32, control/rbf.py), the
 * extraction (eqs. 49-51, control/extraction.py), the inverse of eq. 2 (plant/mixing.py) and the stages of
 * control/common.py. Each function is the Python function of the same name, operation for operation (the same
 * order, so float64 gives the same bits wherever the C library's exp/log/sin/cos/atan/pow are the ones numba calls);
 * the offsets come from the generated blfq_layout.h (the Python layouts themselves). Literals are written RC(x), so
 * that a float32 build computes in float (RC(1.0) is 1.0f) and never promotes to double. */
#ifndef BLFQ_BLOCKS_H
#define BLFQ_BLOCKS_H

#include "blfq.h"
#include "blfq_layout.h"

#ifdef BLFQ_FLOAT32
#define RC(x) x##f
#define REXP expf
#define RLOG logf
#define RSQRT sqrtf
#define RFABS fabsf
#define RCEIL ceilf
#define RPOW powf
#define RCOS cosf
#define RSIN sinf
#define RATAN atanf
/* _level: rho^(1-n) by pow while its log is below this, else exp of the log (and inf past the float range) */
#define BLFQ_POW_SAFE RC(80.0)
#define BLFQ_LOG_MAX RC(88.72)
/* the quantizer's fast path holds the output only this far inside its band (relative); the band's edges are
 * recomputed from the held output, a few ulps off the levels: 1e-12 in double, 1e-5 in float (about 80 ulps) */
#define BLFQ_BAND_MARGIN RC(1e-5)
#else
#define RC(x) x
#define REXP exp
#define RLOG log
#define RSQRT sqrt
#define RFABS fabs
#define RCEIL ceil
#define RPOW pow
#define RCOS cos
#define RSIN sin
#define RATAN atan
#define BLFQ_POW_SAFE 700.0
#define BLFQ_LOG_MAX 709.78
#define BLFQ_BAND_MARGIN 1e-12
#endif

/* Python's max(a, b) and min(a, b) (numba's too): the first unless the second is larger (smaller) */
#define PYMAX(a, b) ((b) > (a) ? (b) : (a))
#define PYMIN(a, b) ((b) < (a) ? (b) : (a))

/* ==== the boundary Phi(t), eqs. 7-9 (control/boundary.py) ================================================== */

/* One branch of eq. 7 and its exact first and second time derivatives (unscaled): Phi = h E + mue with
 * h = mu0 - t/Tc, E = exp(1 - Tc/(Tc - t)); (mue, 0, 0) for t >= Tc (Remark 3) and where E underflows. */
static void branch_eval(real t, real mu0, real mue, real Tc, real *phi, real *phid, real *phidd)
{
    if (t >= Tc) {
        *phi = mue; *phid = RC(0.0); *phidd = RC(0.0);
        return;
    }
    real w = Tc - t;
    real E = REXP(RC(1.0) - Tc / w);
    if (E == RC(0.0)) {
        *phi = mue; *phid = RC(0.0); *phidd = RC(0.0);
        return;
    }
    real h = mu0 - t / Tc;
    real g1 = -Tc / (w * w);
    real g2 = -RC(2.0) * Tc / (w * w * w);
    *phi = h * E + mue;
    *phid = -E / Tc + h * E * g1;
    *phidd = -RC(2.0) * E * g1 / Tc + h * E * (g1 * g1 + g2);
}

/* Largest dip of an eq. 7 branch below its mue: w*^2 exp(1 - 1/w*), w* = (-1 + sqrt(1 + 4c))/2, c = 1 - mu0. */
static real dip_bound(real mu0)
{
    real c = RC(1.0) - mu0;
    if (c <= RC(0.0)) return RC(0.0);
    real w = RC(0.5) * (-RC(1.0) + RSQRT(RC(1.0) + RC(4.0) * c));
    return w * w * REXP(RC(1.0) - RC(1.0) / w);
}

/* Coefficients c_0..c_5 of the eq. 7 transition quintic in s = (t - t_k)/dt (Remark 1, Hermite, n = 2). */
static void transition_coeffs_into(real y0, real y0d, real y0dd, real y1, real y1d, real y1dd, real dt, real *c)
{
    c[0] = y0;
    c[1] = dt * y0d;
    c[2] = RC(0.5) * dt * dt * y0dd;
    real r0 = y1 - (c[0] + c[1] + c[2]);
    real r1 = dt * y1d - (c[1] + RC(2.0) * c[2]);
    real r2 = dt * dt * y1dd - RC(2.0) * c[2];
    c[3] = RC(10.0) * r0 - RC(4.0) * r1 + RC(0.5) * r2;
    c[4] = -RC(15.0) * r0 + RC(7.0) * r1 - r2;
    c[5] = RC(6.0) * r0 - RC(3.0) * r1 + RC(0.5) * r2;
}

/* P(s), P'(s), P''(s) of sum c_j s^j (Horner). */
static void quintic_eval(const real *c, real s, real *pp, real *dpp, real *ddpp)
{
    real p = c[5];
    real dp = RC(5.0) * c[5];
    real ddp = RC(20.0) * c[5];
    p = p * s + c[4];
    dp = dp * s + RC(4.0) * c[4];
    ddp = ddp * s + RC(12.0) * c[4];
    p = p * s + c[3];
    dp = dp * s + RC(3.0) * c[3];
    ddp = ddp * s + RC(6.0) * c[3];
    p = p * s + c[2];
    dp = dp * s + RC(2.0) * c[2];
    ddp = ddp * s + RC(2.0) * c[2];
    p = p * s + c[1];
    dp = dp * s + c[1];
    p = p * s + c[0];
    *pp = p; *dpp = dp; *ddpp = ddp;
}

static const real BLFQ_BINOM[6][6] = {
    {RC(1.0), RC(0.0), RC(0.0), RC(0.0), RC(0.0), RC(0.0)},
    {RC(1.0), RC(1.0), RC(0.0), RC(0.0), RC(0.0), RC(0.0)},
    {RC(1.0), RC(2.0), RC(1.0), RC(0.0), RC(0.0), RC(0.0)},
    {RC(1.0), RC(3.0), RC(3.0), RC(1.0), RC(0.0), RC(0.0)},
    {RC(1.0), RC(4.0), RC(6.0), RC(4.0), RC(1.0), RC(0.0)},
    {RC(1.0), RC(5.0), RC(10.0), RC(10.0), RC(5.0), RC(1.0)},
};

/* C(r, i) / C(5, i), the Bernstein conversion's factors: the same quotients the Python divides at run time (each
 * a correctly rounded quotient of two small integers, folded here at compile time), without 336 divisions a call
 * (a VDIV is 14 cycles on a Cortex-M4). */
#define BQ(r, i, d) (RC(r) / RC(d))
static const real BLFQ_BERN[6][6] = {
    {BQ(1.0, 0, 1.0), RC(0.0), RC(0.0), RC(0.0), RC(0.0), RC(0.0)},
    {BQ(1.0, 0, 1.0), BQ(1.0, 1, 5.0), RC(0.0), RC(0.0), RC(0.0), RC(0.0)},
    {BQ(1.0, 0, 1.0), BQ(2.0, 1, 5.0), BQ(1.0, 2, 10.0), RC(0.0), RC(0.0), RC(0.0)},
    {BQ(1.0, 0, 1.0), BQ(3.0, 1, 5.0), BQ(3.0, 2, 10.0), BQ(1.0, 3, 10.0), RC(0.0), RC(0.0)},
    {BQ(1.0, 0, 1.0), BQ(4.0, 1, 5.0), BQ(6.0, 2, 10.0), BQ(4.0, 3, 10.0), BQ(1.0, 4, 5.0), RC(0.0)},
    {BQ(1.0, 0, 1.0), BQ(5.0, 1, 5.0), BQ(10.0, 2, 10.0), BQ(10.0, 3, 10.0), BQ(5.0, 4, 5.0), BQ(1.0, 5, 1.0)},
};
#undef BQ

/* Rigorous lower bound of the quintic over s in [0, 1]: its Bernstein coefficients on 16 sub-intervals. */
static real transition_min_bound_into(const real *c, real *q)
{
    real h = RC(1.0) / (real)BLFQ_NPIECES;
    real lo = (real)INFINITY;
    for (int piece = 0; piece < BLFQ_NPIECES; piece++) {
        real a0 = (real)piece * h;
        real hi = RC(1.0);
        for (int i = 0; i < 6; i++) {
            real acc = RC(0.0);
            real ap = RC(1.0);
            for (int k = i; k < 6; k++) {
                acc += BLFQ_BINOM[k][i] * c[k] * ap;
                ap *= a0;
            }
            q[i] = acc * hi;
            hi *= h;
        }
        for (int r = 0; r < 6; r++) {
            real b = RC(0.0);
            for (int i = 0; i < r + 1; i++) b += BLFQ_BERN[r][i] * q[i]; /* C(r,i)/C(5,i) q_i */
            if (b < lo) lo = b;
        }
    }
    return lo;
}

/* Unscaled eq. 7 at t from the state (old branch before t_k, the quintic, then the current branch). */
static void adjustable_eval(real t, const real *bp, const real *bs, real *phi, real *phid, real *phidd)
{
    real Tc = bp[BP_TC];
    if (bs[BS_INTRANS] != RC(0.0)) {
        real tk = bs[BS_TK];
        real dtk = bs[BS_DTK];
        if (t < tk) {
            branch_eval(t, bs[BS_MU0_OLD], bs[BS_MUE_OLD], Tc, phi, phid, phidd);
            return;
        }
        if (t < tk + dtk) {
            real s = (t - tk) / dtk;
            real p, dp, ddp;
            quintic_eval(bs + BS_C0, s, &p, &dp, &ddp);
            *phi = p; *phid = dp / dtk; *phidd = ddp / (dtk * dtk);
            return;
        }
    }
    branch_eval(t, bs[BS_MU0], bs[BS_MUE], Tc, phi, phid, phidd);
}

/* (Phi, Phi_dot, Phi_ddot) at t for the current state; never adjusts (eqs. 7, 9, constant). */
static void boundary_eval(real t, const real *bp, const real *bs, real *phi_o, real *phid_o, real *phidd_o)
{
    real kind = bp[BP_KIND];
    real scale = bp[BP_SCALE];
    real phi, phid, phidd;
    if (kind == KIND_ADJUSTABLE) {
        adjustable_eval(t, bp, bs, &phi, &phid, &phidd);
    } else if (kind == KIND_EXPONENTIAL) {
        real alpha = bp[BP_ALPHA];
        real fin = bp[BP_EXPFINAL];
        real amp = (bp[BP_MU0] + bp[BP_MUE] - fin) * REXP(-alpha * t);
        phi = amp + fin;
        phid = -alpha * amp;
        phidd = alpha * alpha * amp;
    } else {
        phi = bp[BP_MU0] + bp[BP_MUE];
        phid = RC(0.0);
        phidd = RC(0.0);
    }
    *phi_o = scale * phi; *phid_o = scale * phid; *phidd_o = scale * phidd;
}

/* (Phi, Phi_dot) at t, then the adjustment law of eq. 8 with its strengthenings (bs updated in place): a new
 * adjustment starts at t_k = t when l |z| < Phi(t), t + a dt_k < Tc, mu0' > mue' > mu_star (mu0' = l_mu0 mu0,
 * mue' = l_mue mue), t > 0, mue' - dip_bound(mu0') > mu_star and the transition's lower bound > mu_star. */
static void boundary_update(real t, real z_abs, const real *bp, real *bs, real *phi_o, real *phid_o)
{
    if (bs[BS_INTRANS] != RC(0.0) && t >= bs[BS_TK] + bs[BS_DTK]) bs[BS_INTRANS] = RC(0.0);
    real phi, phid, phidd;
    boundary_eval(t, bp, bs, &phi, &phid, &phidd);
    *phi_o = phi; *phid_o = phid;
    if (bp[BP_KIND] != KIND_ADJUSTABLE || bp[BP_ADAPT] == RC(0.0) || bs[BS_INTRANS] != RC(0.0)) return;
    real Tc = bp[BP_TC];
    real dtk = bp[BP_DT];
    real mu_star = bp[BP_MUSTAR];
    if (!(t > RC(0.0) && bp[BP_L] * z_abs < phi && t + bp[BP_A] * dtk < Tc)) return;
    real mu0 = bs[BS_MU0];
    real mue = bs[BS_MUE];
    real mu0n = bp[BP_LMU0] * mu0;
    real muen = bp[BP_LMUE] * mue;
    if (!(mu0n > muen && muen > mu_star)) return;
    if (!(muen - dip_bound(mu0n) > mu_star)) {
        bs[BS_NREFUSED] += RC(1.0);
        return;
    }
    real y0, y0d, y0dd, y1, y1d, y1dd;
    branch_eval(t, mu0, mue, Tc, &y0, &y0d, &y0dd);
    branch_eval(t + dtk, mu0n, muen, Tc, &y1, &y1d, &y1dd);
    real *c = bs + BS_SCRATCH;
    transition_coeffs_into(y0, y0d, y0dd, y1, y1d, y1dd, dtk, c);
    if (!(transition_min_bound_into(c, bs + BS_SCRATCH + 6) > mu_star)) {
        bs[BS_NREFUSED] += RC(1.0);
        return;
    }
    bs[BS_MU0_OLD] = mu0;
    bs[BS_MUE_OLD] = mue;
    bs[BS_MU0] = mu0n;
    bs[BS_MUE] = muen;
    bs[BS_TK] = t;
    bs[BS_DTK] = dtk;
    for (int j = 0; j < 6; j++) bs[BS_C0 + j] = c[j];
    bs[BS_INTRANS] = RC(1.0);
    bs[BS_M] += RC(1.0);
}

/* boundary_step_at: (Phi, Phi_dot) with the parameters at p and the state at s; the settled adjustable, the
 * constant and the exponential kinds at once, everything else boundary_update. */
static void boundary_step_at(real t, real z_abs, const real *p, real *s, real *phi, real *phid)
{
    real kind = p[BP_KIND];
    real scale = p[BP_SCALE];
    if (kind == KIND_ADJUSTABLE && s[BS_INTRANS] == RC(0.0) && t >= p[BP_TC]) {
        *phi = scale * s[BS_MUE]; *phid = RC(0.0);
        return;
    }
    if (kind == KIND_CONSTANT) {
        *phi = scale * (p[BP_MU0] + p[BP_MUE]); *phid = scale * RC(0.0);
        return;
    }
    if (kind == KIND_EXPONENTIAL) {
        real fin = p[BP_EXPFINAL];
        real alpha = p[BP_ALPHA];
        real amp = (p[BP_MU0] + p[BP_MUE] - fin) * REXP(-alpha * t);
        *phi = scale * (amp + fin); *phid = scale * (-alpha * amp);
        return;
    }
    boundary_update(t, z_abs, p, s, phi, phid);
}

/* boundary_step_shared: a boundary that never adjusts is evaluated once per t and read back from the memo. */
static void boundary_step_shared(real t, real z_abs, const real *p, real *s, real *memo, real *phi, real *phid)
{
    if (p[BP_ADAPT] != RC(0.0)) {
        boundary_step_at(t, z_abs, p, s, phi, phid);
        return;
    }
    if (memo[MEMO_T] == t) {
        *phi = memo[MEMO_PHI]; *phid = memo[MEMO_PHI_DOT];
        return;
    }
    boundary_step_at(t, z_abs, p, s, phi, phid);
    memo[MEMO_T] = t;
    memo[MEMO_PHI] = *phi;
    memo[MEMO_PHI_DOT] = *phid;
}

/* ==== the hysteretic quantizer, eqs. 4-5 (control/quantizer.py) =========================================== */

/* Level u_n = rho^(1-n) u_min of eq. 4 (n >= 1), without intermediate overflow for huge n. */
static real q_level(long long n, real rho, real u_min)
{
    real e = (RC(1.0) - (real)n) * RLOG(rho);
    if (e < BLFQ_POW_SAFE) return u_min * RPOW(rho, RC(1.0) - (real)n);
    real le = RLOG(u_min) + e;
    if (le > BLFQ_LOG_MAX) return (real)INFINITY;
    return REXP(le);
}

/* _level_t: from the table at t when it holds level n, else computed. */
static real q_level_t(long long n, real rho, real u_min, const real *t)
{
    if (t[QT_OK] != RC(0.0) && 1 <= n && (real)n <= t[QT_N]) return t[QT_LEVELS + n - 1];
    return q_level(n, rho, u_min);
}

/* _index_t: the n >= 1 with u_n/c < a <= u_{n+1}/c, c = 1 or 1 + delta, from logarithms, corrected against the
 * levels themselves. */
static long long q_index_t(real a, int c_is_1pd, real rho, real u_min, real delta, const real *t)
{
    real c = c_is_1pd ? RC(1.0) + delta : RC(1.0);
    real k;
    if (t[QT_OK] != RC(0.0)) {
        real lc = c_is_1pd ? t[QT_LOG_1PD] : RC(0.0);
        k = (RLOG(a) + lc - t[QT_LOG_UMIN]) / -t[QT_LOG_RHO];
    } else {
        k = (RLOG(a) + RLOG(c) - RLOG(u_min)) / -RLOG(rho);
    }
    if (!(k < RC(4.0e15))) k = RC(4.0e15);
    long long n = (long long)RCEIL(k);
    if (n < 1) n = 1;
    for (int fix = 0; fix < BLFQ_MAX_FIX; fix++) {
        if (n > 1 && a <= q_level_t(n, rho, u_min, t) / c) {
            n -= 1;
        } else if (a > q_level_t(n + 1, rho, u_min, t) / c) {
            n += 1;
        } else {
            break;
        }
    }
    return n;
}

static real q_set(real *qs, long long code, real out)
{
    qs[QS_CODE] = (real)code;
    qs[QS_OUT] = out;
    return out;
}

/* eq. 4's rising rows for |u| = a: u_n on (u_n, u_n/(1-delta)], u_n (1+delta) on (u_n/(1-delta), u_{n+1}]. */
static real q_rising(real a, real s, real rho, real u_min, real delta, real *qs, const real *t)
{
    if (a < u_min) return q_set(qs, 0, RC(0.0));
    long long n = q_index_t(a, 0, rho, u_min, delta, t);
    real un = q_level_t(n, rho, u_min, t);
    if (a <= un / (RC(1.0) - delta)) return q_set(qs, 2 * n - 1, s * un);
    return q_set(qs, 2 * n, s * un * (RC(1.0) + delta));
}

/* eq. 4's falling rows: 0 on [0, u_min/(1+delta)], u_n on (u_n/(1+delta), u_n], u_n (1+delta) on (u_n, ...]. */
static real q_falling(real a, real s, real rho, real u_min, real delta, real *qs, const real *t)
{
    if (a <= u_min / (RC(1.0) + delta)) return q_set(qs, 0, RC(0.0));
    long long n = q_index_t(a, 1, rho, u_min, delta, t);
    real un = q_level_t(n, rho, u_min, t);
    if (a <= un) return q_set(qs, 2 * n - 1, s * un);
    return q_set(qs, 2 * n, s * un * (RC(1.0) + delta));
}

/* quantizer_update_tab: one sample of eq. 4 (the slow path); a NaN or infinite u is returned as is. */
static real quantizer_update_tab(real u, real rho, real u_min, real *qs, const real *t)
{
    if (!(RC(0.0) < rho && rho < RC(1.0) && u_min > RC(0.0))) return (real)NAN;
    real a = RFABS(u);
    if (!(a < (real)INFINITY)) return u;
    real delta = (RC(1.0) - rho) / (RC(1.0) + rho);
    long long code = (long long)qs[QS_CODE];
    real q = qs[QS_OUT];
    real s = u >= RC(0.0) ? RC(1.0) : -RC(1.0);
    if (code <= 0) {
        if (a < u_min) return q_set(qs, 0, RC(0.0));
        return q_rising(a, s, rho, u_min, delta, qs, t);
    }
    if ((u > RC(0.0)) != (q > RC(0.0))) return q_rising(a, s, rho, u_min, delta, qs, t);
    long long n = (code + 1) / 2;
    real un = q_level_t(n, rho, u_min, t);
    real lo, hi;
    if (code % 2 == 1) {
        lo = un / (RC(1.0) + delta);
        hi = un / (RC(1.0) - delta);
    } else {
        lo = un;
        hi = q_level_t(n + 1, rho, u_min, t);
    }
    if (a > hi) return q_rising(a, s, rho, u_min, delta, qs, t);
    if (a <= lo) return q_falling(a, s, rho, u_min, delta, qs, t);
    return q;
}

/* quantizer_step_tab: the held output at once while |u| is comfortably inside its band, else the slow path. */
static real quantizer_step_tab(real u, real rho, real u_min, real *qs, const real *t)
{
    real q = qs[QS_OUT];
    if (qs[QS_CODE] > RC(0.0) && (u > RC(0.0)) == (q > RC(0.0)) && RC(0.0) < rho && rho < RC(1.0)) {
        real a = RFABS(u);
        real aq = RFABS(q);
        real delta = (RC(1.0) - rho) / (RC(1.0) + rho);
        if (aq / (RC(1.0) + delta) * (RC(1.0) + BLFQ_BAND_MARGIN) < a
            && a < aq / (RC(1.0) - delta) * (RC(1.0) - BLFQ_BAND_MARGIN))
            return q;
    }
    return quantizer_update_tab(u, rho, u_min, qs, t);
}

/* ==== the command filter of eq. 19 (control/command_filter.py) ============================================= */

/* (xi, xi_dot) at the current sample; on the first call the filter is set to xi = alpha, xi_dot = 0. */
static void filter_output_at(real alpha, real *s, real *xi, real *xi_dot)
{
    if (s[FS_INIT] == RC(0.0)) {
        s[FS_XI] = alpha;
        s[FS_XIDOT] = RC(0.0);
        s[FS_INIT] = RC(1.0);
    }
    *xi = s[FS_XI]; *xi_dot = s[FS_XIDOT];
}

/* Advance the filter one step with alpha held (exact ZOH update of eq. 19). */
static void filter_advance_at(real alpha, const real *p, real *s)
{
    real x0 = s[FS_XI], x1 = s[FS_XIDOT];
    s[FS_XI] = p[FP_A00] * x0 + p[FP_A01] * x1 + p[FP_B0] * alpha;
    s[FS_XIDOT] = p[FP_A10] * x0 + p[FP_A11] * x1 + p[FP_B1] * alpha;
}

/* xi'' from eq. 19 itself: -2 p wn xi' - wn^2 (xi - alpha). */
static real filter_accel_at(real alpha, const real *p, const real *s)
{
    real wn = p[FP_WN], damping = p[FP_DAMPING];
    return -RC(2.0) * damping * wn * s[FS_XIDOT] - wn * wn * (s[FS_XI] - alpha);
}

/* ==== the RBF block, eqs. 15, 28, 32 (control/rbf.py rbf_fused) =========================================== */

/* The basis of eq. 15 at X = (x0, x1) (one exponential when the centres lie on a lattice), W^T phi with the
 * weights before this sample's update, and the exact discrete update of eq. 32, in one pass over the nodes. */
static real rbf_fused(const real *cp, real *cs, int n, real x0, real x1, int o_centres, real width, real step,
                      int o_mult, int o_const, int o_w, real eta, real decay, real gamma, int mmax, int o_pow)
{
    real inv = RC(1.0) / (width * width);
    real arg = step * (x0 + x1) * inv;
    real gain = (RC(1.0) - decay) * eta / gamma;
    real west = RC(0.0);
    if (step <= RC(0.0) || !(RFABS(arg) < RC(40.0))) {
        for (int j = 0; j < n; j++) {
            real c = cp[o_centres + j];
            real d0 = x0 - c;
            real d1 = x1 - c;
            real ph = REXP(-(d0 * d0 + d1 * d1) * RC(0.5) * inv);
            real wj = cs[o_w + j];
            west += wj * ph;
            cs[o_w + j] = decay * wj + gain * ph;
        }
        return west;
    }
    real base = REXP(-(x0 * x0 + x1 * x1) * RC(0.5) * inv);
    real r = REXP(arg);
    real rinv = RC(1.0) / r;
    int neg = o_pow + MAX_POWER + 1;
    real pp = RC(1.0);
    real pn = RC(1.0);
    cs[o_pow] = RC(1.0);
    cs[neg] = RC(1.0);
    for (int k = 1; k < mmax + 1; k++) {
        pp *= r;
        pn *= rinv;
        cs[o_pow + k] = pp;
        cs[neg + k] = pn;
    }
    for (int j = 0; j < n; j++) {
        int m = (int)cp[o_mult + j];
        real p = m > 0 ? cs[o_pow + m] : cs[neg - m];
        real ph = base * p * cp[o_const + j];
        real wj = cs[o_w + j];
        west += wj * ph;
        cs[o_w + j] = decay * wj + gain * ph;
    }
    return west;
}

/* ==== extraction (eqs. 49-51) and the inverse of eq. 2 ===================================================== */

/* (phi_d, theta_d, U_1) from eqs. 49-51, with the floor on u_3 and the tilt clip (control/extraction.py). */
static void extract_attitude(real u1, real u2, real u3, real psi_d, real u3_min, real tilt_max, real *phi_o,
                             real *theta_o, real *thrust)
{
    u3 = PYMAX(u3, u3_min);
    real cps = RCOS(psi_d), sps = RSIN(psi_d);
    real theta = RATAN((u1 * cps + u2 * sps) / u3);               /* eq. 49 */
    theta = PYMIN(PYMAX(theta, -tilt_max), tilt_max);
    real phi = RATAN(RCOS(theta) * (u1 * sps - u2 * cps) / u3);    /* eq. 50 */
    phi = PYMIN(PYMAX(phi, -tilt_max), tilt_max);
    *phi_o = phi; *theta_o = theta;
    *thrust = u3 / (RCOS(phi) * RCOS(theta));                      /* eq. 51 */
}

/* Inverse of eq. 2: (U_1..U_4) -> rotor forces [N] with the nominal vehicle p (plant/mixing.py). */
static void inputs_to_forces(const real *u, const real *p, real *out)
{
    real s = p[P_M] * u[0];
    real a = p[P_JXX] * u[1] / p[P_L];
    real b = p[P_JYY] * u[2] / p[P_L];
    real c = p[P_JZZ] * u[3] * p[P_K] / p[P_B];
    out[0] = RC(0.25) * (s + a + b + c);
    out[1] = RC(0.25) * (s + a - b - c);
    out[2] = RC(0.25) * (s - a - b + c);
    out[3] = RC(0.25) * (s - a + b - c);
}

/* ==== the stages every cascade shares (control/common.py) ================================================== */

/* What cs[S_SENT + i] holds for a transmission of q at the quantizer's code: 1 + code, negative unless q > 0. */
static real sent_code(real q, real code)
{
    return q > RC(0.0) ? code + RC(1.0) : -(code + RC(1.0));
}

/* The event trigger on slot i: q is sent when it differs from the held v by at least delta_t |v| + m (relative
 * rule) or m (fixed rule); returns what the vehicle holds after this sample. */
static real trigger_send(int i, real q, const real *cp, real *cs, int o)
{
    real held = cs[S_HELD + i];
    real gap = RFABS(q - held);
    real thr = cp[H_TRIG_ABS];
    if (cp[H_TRIG] == TRIG_RELATIVE) thr += cp[H_TRIG_REL] * RFABS(held);
    if (q != held && !(gap < thr)) {
        cs[S_HELD + i] = q;
        cs[S_SENT + i] = sent_code(q, cs[o + QS_CODE]);
        return q;
    }
    return held;
}

/* Q(u) of eqs. 4-5 on quantizer slot i, noting a transmission in cs[S_SENT + i]; identity when disabled. */
static real quantize(int i, real u, const real *cp, real *cs)
{
    if (cp[H_QON] == RC(0.0)) return u;
    int o = S_Q + i * QS_SIZE;
    real before = cs[o + QS_OUT];
    real q = quantizer_step_tab(u, cp[H_RHO], cp[H_UMIN], cs + o, cp + H_QTAB);
    if (cp[H_TRIG] != RC(0.0)) return trigger_send(i, q, cp, cs, o);
    if (q != before) cs[S_SENT + i] = sent_code(q, cs[o + QS_CODE]);
    return q;
}

/* The quantizer on channel input u_{i+1} when the placement is "channels" (eq. 3), else identity. */
static real quantize_channel(int i, real u, const real *cp, real *cs)
{
    if (cp[H_QPLACE] == RC(0.0)) return quantize(i, u, cp, cs);
    return u;
}

/* Quantize U_1..U_4 (placement "commands"), clamp the thrust, and map to rotor forces (inverse eq. 2). */
static void finish(real u1, real u2, real u3, real u4, const real *cp, real *cs, real *out)
{
    real *uu = out + OUT_U;
    uu[0] = u1; uu[1] = u2; uu[2] = u3; uu[3] = u4;
    if (cp[H_QPLACE] == RC(1.0)) {
        for (int k = 0; k < 4; k++) uu[k] = quantize(k, uu[k], cp, cs);
    }
    uu[0] = PYMIN(PYMAX(uu[0], cp[H_U1MIN]), cp[H_U1MAX]);
    inputs_to_forces(uu, cp + H_VEH, out + OUT_F);
}

/* From the position channels' u_1..u_3 (eqs. 46-48) to the attitude loop's references: quantize, extract phi_d,
 * theta_d, U_1 (eqs. 49-51) and filter the angles (eq. 19); returns U_1 and the references with their rates and
 * accelerations in r[0..5] = (phi_d, theta_d, phi_d', theta_d', phi_d'', theta_d''). */
static real position_stage(real ux, real uy, real uz, real psi_d, const real *cp, real *cs, real *out, real *r)
{
    out[OUT_URAW] = ux; out[OUT_URAW + 1] = uy; out[OUT_URAW + 2] = uz;
    real qx = quantize_channel(0, ux, cp, cs);
    real qy = quantize_channel(1, uy, cp, cs);
    real qz = quantize_channel(2, uz, cp, cs);
    out[OUT_UQ] = qx; out[OUT_UQ + 1] = qy; out[OUT_UQ + 2] = qz;
    real phi_raw, theta_raw, u1;
    extract_attitude(qx, qy, qz, psi_d, cp[H_U3MIN], cp[H_TILT], &phi_raw, &theta_raw, &u1);
    /* attitude_reference: the filters' outputs, their accelerations, then the advance with the raw inputs */
    filter_output_at(phi_raw, cs + S_ATTF_PHI, &r[0], &r[2]);
    filter_output_at(theta_raw, cs + S_ATTF_THETA, &r[1], &r[3]);
    r[4] = filter_accel_at(phi_raw, cp + H_ATTF, cs + S_ATTF_PHI);
    r[5] = filter_accel_at(theta_raw, cp + H_ATTF, cs + S_ATTF_THETA);
    filter_advance_at(phi_raw, cp + H_ATTF, cs + S_ATTF_PHI);
    filter_advance_at(theta_raw, cp + H_ATTF, cs + S_ATTF_THETA);
    out[OUT_ATT + ATT_PHI] = r[0]; out[OUT_ATT + ATT_THETA] = r[1];
    out[OUT_ATT + ATT_PHI_DOT] = r[2]; out[OUT_ATT + ATT_THETA_DOT] = r[3];
    return u1;
}

/* From the attitude channels' u_4..u_6 to rotor commands: quantize (placement "channels"), log, finish. */
static void attitude_stage(real u1, real u4, real u5, real u6, const real *cp, real *cs, real *out)
{
    out[OUT_URAW + 3] = u4; out[OUT_URAW + 4] = u5; out[OUT_URAW + 5] = u6;
    real q4 = quantize_channel(3, u4, cp, cs);
    real q5 = quantize_channel(4, u5, cp, cs);
    real q6 = quantize_channel(5, u6, cp, cs);
    out[OUT_UQ + 3] = q4; out[OUT_UQ + 4] = q5; out[OUT_UQ + 5] = q6;
    finish(u1, q4, q5, q6, cp, cs, out);
}

#endif
