/* blfquad's exported controller as the Crazyflie firmware's out-of-tree controller (CONFIG_CONTROLLER_OOT).
 *
 * Written against the firmware's public interface (src/modules/interface/controller/controller.h and
 * stabilizer_types.h of the user's own checkout; nothing of the firmware is in this file). The firmware calls
 * controllerOutOfTree at every stabilizer step (1 kHz); the exported step must have the same control step (checked by
 * controllerOutOfTreeTest). The flight's clock t starts at 0 with the first position setpoint (the barriers Phi(t)
 * are functions of it: start from a hover near the reference); a setpoint without an absolute z resets the state
 * and commands no thrust. The command is the firmware's force-torque mode (thrust [N], torques [N m]); the
 * firmware's own power distribution maps it to the motors. */
#include "controller.h"

#include "blfq.h"
#include "blfq_scenario.h"
#include "blfq_cf_convert.h"

static blfq_state blfq_cf_state; /* the core's state: the one object this adapter owns */
static real blfq_cf_meas[12], blfq_cf_ref[12], blfq_cf_out[BLFQ_OUT_SIZE];
static stabilizerStep_t blfq_cf_tick0;
static bool blfq_cf_flying;

void controllerOutOfTreeInit(void)
{
    blfq_init(&blfq_cf_state);
    blfq_cf_flying = false;
}

bool controllerOutOfTreeTest(void)
{
    return BLFQ_DT > (real)0.00099 && BLFQ_DT < (real)0.00101 && sizeof(real) == sizeof(float);
}

void controllerOutOfTree(control_t *control, const setpoint_t *setpoint, const sensorData_t *sensors,
                         const state_t *state, const stabilizerStep_t stabilizerStep)
{
    control->controlMode = controlModeForceTorque;
    if (setpoint->mode.z != modeAbs) {
        controllerOutOfTreeInit();
        control->thrustSi = 0.0f;
        control->torque[0] = control->torque[1] = control->torque[2] = 0.0f;
        return;
    }
    if (!blfq_cf_flying) {
        blfq_cf_tick0 = stabilizerStep;
        blfq_cf_flying = true;
    }
    real t = (real)(stabilizerStep - blfq_cf_tick0) * BLFQ_DT;
    const quaternion_t *qt = &state->attitudeQuaternion;
    float quat[4] = {qt->x, qt->y, qt->z, qt->w};
    float gyro[3] = {sensors->gyro.x, sensors->gyro.y, sensors->gyro.z};
    float pos[3] = {state->position.x, state->position.y, state->position.z};
    float vel[3] = {state->velocity.x, state->velocity.y, state->velocity.z};
    blfq_cf_measure(quat, gyro, pos, vel, blfq_cf_meas);
    float spos[3] = {setpoint->position.x, setpoint->position.y, setpoint->position.z};
    float svel[3] = {setpoint->velocity.x, setpoint->velocity.y, setpoint->velocity.z};
    float sacc[3] = {setpoint->acceleration.x, setpoint->acceleration.y, setpoint->acceleration.z};
    blfq_cf_reference(spos, svel, sacc, setpoint->attitude.yaw, setpoint->attitudeRate.yaw, blfq_cf_ref);
    blfq_step(&blfq_cf_state, t, blfq_cf_meas, blfq_cf_ref, blfq_cf_out);
    float thrust, torque[3];
    blfq_cf_force_torque(blfq_cf_out, BLFQ_CP, &thrust, torque);
    if (!(thrust == thrust) || !(torque[0] == torque[0]) || !(torque[1] == torque[1]) || !(torque[2] == torque[2])) {
        thrust = 0.0f; /* a non-finite command: none (the core's state is left as it is) */
        torque[0] = torque[1] = torque[2] = 0.0f;
    }
    control->thrustSi = thrust;
    control->torque[0] = torque[0];
    control->torque[1] = torque[1];
    control->torque[2] = torque[2];
}
