/* blfquad's controllers as embedded C99: the public interface.
 *
 * A step has the numba step's signature over the same flat arrays (src/blfquad/control/common.py):
 *   step(t, meas, ref, cp, cs, out)
 *   t     time of the control sample [s] (t_k = k h from 0)
 *   meas  the 12 measured states x, y, z [m], phi, theta, psi [rad] (ZYX Euler angles), vx, vy, vz [m/s],
 *         phi', theta', psi' [rad/s] (layout X_* of src/blfquad/vectors.py)
 *   ref   the 12 reference values x, y, z [m], vx, vy, vz [m/s], ax, ay, az [m/s^2], psi [rad], psi' [rad/s],
 *         psi'' [rad/s^2] (layout REF_*)
 *   cp    the parameters (the common header H_*, then the controller's block): constant over a flight
 *   cs    the controller's state (the common header S_*, then the controller's block): the caller owns it
 *   out   what the step writes (OUT_*): out[0..3] the four rotor force commands [N], out[4..7] U_1..U_4 as
 *         transmitted, then the logged signals (u, Q(u), z, Phi, the attitude references, xi)
 * No dynamic memory, no global state: everything a step reads or writes is in these arrays.
 *
 * `real` is float with -DBLFQ_FLOAT32, else double. Only <math.h> is used.
 */
#ifndef BLFQ_H
#define BLFQ_H

#include <math.h>

#ifdef BLFQ_FLOAT32
typedef float real;
#define BLFQ_PRECISION "float32"
#else
typedef double real;
#define BLFQ_PRECISION "float64"
#endif

#ifdef __cplusplus
extern "C" {
#endif

void blfq_ftaqc_step(real t, const real *meas, const real *ref, const real *cp, real *cs, real *out);
void blfq_ftaqc_lag_step(real t, const real *meas, const real *ref, const real *cp, real *cs, real *out);

/* The exported scenario (blfq_scenario.c, with the generated blfq_scenario.h): its parameters compiled in. */
int blfq_cp_size(void);
int blfq_cs_size(void);
int blfq_out_size(void);
int blfq_real_size(void);             /* sizeof(real): 4 or 8 */
const real *blfq_params(void);        /* the scenario's packed parameters (BLFQ_CP) */
void blfq_init_flat(real *cs);        /* a fresh state: BLFQ_CS0 copied into cs[blfq_cs_size()] */
void blfq_step_flat(real t, const real *meas, const real *ref, real *cs, real *out); /* the controller's step */

#ifdef __cplusplus
}
#endif

#endif
