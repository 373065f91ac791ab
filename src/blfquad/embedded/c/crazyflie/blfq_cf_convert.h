/* The Crazyflie adapter's conversions, free of the firmware's types (so that the host can test them): the
 * estimator's state to the core's 12 measured states, the setpoint to its reference, and the core's U_1..U_4 to the
 * firmware's force-torque command. Frames: the Crazyflie's world frame is x forward, y left, z up, and its body
 * frame the same (FLU), as eq. 1's (z up, ZYX Euler angles phi, theta, psi). */
#ifndef BLFQ_CF_CONVERT_H
#define BLFQ_CF_CONVERT_H

#include "blfq.h"
#include "blfq_layout.h"

#define BLFQ_DEG ((real)0.017453292519943295)
#ifdef BLFQ_FLOAT32
#define CF_ATAN2 atan2f
#define CF_ASIN asinf
#define CF_SIN sinf
#define CF_COS cosf
#define CF_TAN tanf
#else
#define CF_ATAN2 atan2
#define CF_ASIN asin
#define CF_SIN sin
#define CF_COS cos
#define CF_TAN tan
#endif

/* meas[12] from the attitude quaternion (x, y, z, w), the gyro's body rates [deg/s], the position [m] and the
 * world-frame velocity [m/s]: ZYX Euler angles, and their rates from the body rates (p, q, r) by the ZYX kinematics
 * phi' = p + (q sin phi + r cos phi) tan theta, theta' = q cos phi - r sin phi,
 * psi' = (q sin phi + r cos phi) / cos theta. */
static void blfq_cf_measure(const float quat[4], const float gyro_dps[3], const float pos[3], const float vel[3],
                            real *meas)
{
    real x = quat[0], y = quat[1], z = quat[2], w = quat[3];
    real one = (real)1, two = (real)2;
    real s = two * (w * y - z * x);
    if (s > one) s = one;
    if (s < -one) s = -one;
    real phi = CF_ATAN2(two * (w * x + y * z), one - two * (x * x + y * y));
    real theta = CF_ASIN(s);
    real psi = CF_ATAN2(two * (w * z + x * y), one - two * (y * y + z * z));
    real p = gyro_dps[0] * BLFQ_DEG, q = gyro_dps[1] * BLFQ_DEG, r = gyro_dps[2] * BLFQ_DEG;
    real sf = CF_SIN(phi), cf = CF_COS(phi), ct = CF_COS(theta), tt = CF_TAN(theta);
    meas[X_X] = pos[0]; meas[X_Y] = pos[1]; meas[X_Z] = pos[2];
    meas[X_PHI] = phi; meas[X_THETA] = theta; meas[X_PSI] = psi;
    meas[X_VX] = vel[0]; meas[X_VY] = vel[1]; meas[X_VZ] = vel[2];
    meas[X_PHI_DOT] = p + (q * sf + r * cf) * tt;
    meas[X_THETA_DOT] = q * cf - r * sf;
    meas[X_PSI_DOT] = (q * sf + r * cf) / ct;
}

/* ref[12] from a position setpoint: position [m], velocity and acceleration (world) [m/s, m/s^2], yaw [deg] and its
 * rate [deg/s]; psi'' = 0. */
static void blfq_cf_reference(const float pos[3], const float vel[3], const float acc[3], float yaw_deg,
                              float yaw_rate_dps, real *ref)
{
    for (int j = 0; j < 3; j++) {
        ref[REF_X + j] = pos[j];
        ref[REF_VX + j] = vel[j];
        ref[REF_AX + j] = acc[j];
    }
    ref[REF_PSI] = yaw_deg * BLFQ_DEG;
    ref[REF_PSI_DOT] = yaw_rate_dps * BLFQ_DEG;
    ref[REF_PSI_DDOT] = (real)0;
}

/* The force-torque command from the transmitted U_1..U_4 (out[OUT_U..]) and the nominal vehicle of cp (eq. 2: U_1
 * = thrust / m, U_2..U_4 = the body torques over J_xx, J_yy, J_zz): thrust [N], torque[3] [N m]. */
static void blfq_cf_force_torque(const real *out, const real *cp, float *thrust, float torque[3])
{
    const real *v = cp + H_VEH;
    *thrust = (float)(v[P_M] * out[OUT_U]);
    torque[0] = (float)(v[P_JXX] * out[OUT_U + 1]);
    torque[1] = (float)(v[P_JYY] * out[OUT_U + 2]);
    torque[2] = (float)(v[P_JZZ] * out[OUT_U + 3]);
}

#endif
