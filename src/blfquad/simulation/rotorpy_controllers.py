"""RotorPy's own controllers (``update(t, state, flat_output)``, e.g. ``SE3Control``) flown on the RotorPy
plant through blfquad's closed loop (simulation/loop.py) and bookkeeping: the cross-check of blfquad's
compiled ``se3`` against RotorPy's, and a way to score any RotorPy-interface controller like the built-ins."""

from __future__ import annotations

from typing import Any

import numpy as np

from blfquad.control import common as cm
from blfquad.plant.attitude import quat_to_euler
from blfquad.plant.mixing import forces_to_inputs
from blfquad.plant.rotorpy_backend import RotorPyPlant, allocation, flat_output, rotorpy_setup
from blfquad.scenarios.schema import Config
from blfquad.simulation import engine as en
from blfquad.simulation.build import pack, vehicle
from blfquad.simulation.loop import fly
from blfquad.simulation.result import Result
from blfquad.simulation.runner import assemble, check_log_size, foreign_config, resolve


def simulate_rotorpy_controller(
    scenario: str | Config,
    rp_controller: Any,
    sets: list[str] | None = None,
    seed: int | None = None,
    log: bool = True,
    name: str | None = None,
) -> Result:
    """Fly a controller with RotorPy's interface (``update(t, state, flat_output)`` returning a dict with
    ``cmd_motor_speeds``, e.g. RotorPy's ``SE3Control``) on the RotorPy plant of a scenario, through the same
    bookkeeping. It sees RotorPy's true state (not ``[sensor]``). Its speeds go to the plant unchanged (a rotor
    fault still applies); the log's rotor forces are their k_eta Omega^2 mapped back to eq. 2's numbering,
    phi_d/theta_d come from ``cmd_q`` when given, and the constraint monitor runs the Phi_{i,1} boundary on the
    errors as for the baselines."""
    cfg, _ = resolve(scenario, None, sets, seed)
    if log:
        check_log_size(cfg)
    su = rotorpy_setup(cfg)
    p = pack(su.cfg, None, None)  # reference, disturbance and the monitor's boundary, as for any controller
    plant = RotorPyPlant(su, p.dp)
    inv_map = np.linalg.inv(allocation(su.params, su.vehicle))
    pp = vehicle(su.vehicle).pack()
    k_eta = su.params["k_eta"]
    e1 = np.empty(6)

    def law(t: float, meas: np.ndarray, ref: np.ndarray, out: np.ndarray) -> np.ndarray:
        cmd = rp_controller.update(t, plant.state, flat_output(ref))
        speeds = np.asarray(cmd["cmd_motor_speeds"], dtype=float)
        out[:] = 0.0
        out[cm.OUT_F : cm.OUT_F + 4] = inv_map @ (np.sign(speeds) * k_eta * speeds**2)
        forces_to_inputs(out[cm.OUT_F : cm.OUT_F + 4], pp, out[cm.OUT_U : cm.OUT_U + 4])
        if "cmd_q" in cmd:
            qd = np.asarray(cmd["cmd_q"], dtype=float)
            phi_d, theta_d, _ = quat_to_euler(qd[0], qd[1], qd[2], qd[3])
            out[cm.OUT_ATT + cm.ATT_PHI], out[cm.OUT_ATT + cm.ATT_THETA] = phi_d, theta_d
        cm.tracking_error_e1(meas, ref, out[cm.OUT_ATT + cm.ATT_PHI], out[cm.OUT_ATT + cm.ATT_THETA], e1)
        cm.monitor_constraints(t, e1, p.cp, p.cs, out)
        return speeds

    summary, logarr, wall, _ = fly(plant, law, p, log)
    summary[en.R_LINK] = 0.0  # RotorPy's own controller sends its rotor speeds unquantized
    label = name or type(rp_controller).__name__
    conf = foreign_config(su.cfg, label, {"rotorpy": True})
    return assemble(su.cfg, label, conf, summary, logarr, 0, wall, plant.info)


def rotorpy_se3(scenario: str | Config, gains: Any = None, sets: list[str] | None = None) -> Any:
    """RotorPy's own ``SE3Control`` for a scenario's RotorPy vehicle, with blfquad's ``Se3Gains`` (default:
    the scenario's ``[controller.se3]``), for the comparison with the compiled ``se3``."""
    from rotorpy.controllers.quadrotor_control import SE3Control

    cfg, g = resolve(scenario, "se3", sets)
    g = gains or g
    su = rotorpy_setup(cfg)
    ctrl = SE3Control(su.params)
    ctrl.kp_pos = np.array(g.kp_pos, dtype=float)
    ctrl.kd_pos = np.array(g.kd_pos, dtype=float)
    ctrl.kp_att = np.array(g.kp_att, dtype=float)
    ctrl.kd_att = np.array(g.kd_att, dtype=float)
    ctrl.g = su.gravity
    return ctrl
