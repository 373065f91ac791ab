"""From a validated :class:`Config` to the flat arrays the compiled engine reads."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from blfquad.control import common as cm
from blfquad.control.boundary import BP_SIZE, boundary_params
from blfquad.control.command_filter import FP_SIZE, filter_params
from blfquad.control.quantizer import QT_SIZE, quantizer_table
from blfquad.plant import sensing as sn
from blfquad.plant import sensors
from blfquad.plant.native import command_ring_size
from blfquad.plant.params import (
    P_CMD_DELAY,
    P_CMD_RING,
    P_FAULT_EFF,
    P_FAULT_ROTOR,
    P_FAULT_T,
    P_LAG_SPEED,
    P_MOTOR_TAU_DOWN,
    P_SENS,
    P_SIZE,
    Vehicle,
)
from blfquad.scenarios.disturbance import pack_disturbance_table
from blfquad.scenarios.reference import pack_reference_table
from blfquad.scenarios.schema import Config, VehicleConfig


@dataclass
class Packed:
    """Everything one compiled run needs (``cid`` None: no registered controller, the common header and state
    only, for a Python controller, a gym policy or RotorPy's own: the link and the constraint monitor)."""

    cid: int | None
    cp: np.ndarray
    cs: np.ndarray
    pp: np.ndarray
    dp: np.ndarray
    rp: np.ndarray
    x0: np.ndarray
    f0: np.ndarray  # the plant's auxiliary state: 4 rotor forces, then the sensor state (plant/sensing.py)
    n_ctrl: int
    n_sub: int
    plant_dt: float
    box: float

    def args(self, x: np.ndarray, f: np.ndarray, cs: np.ndarray | None = None) -> tuple[tuple, tuple, tuple]:
        """The engine's ``(ctrl, plant, run)`` arguments (engine._closed_loop) flying from state ``x`` and
        auxiliary state ``f`` with controller state ``cs`` (default: this pack's own, updated in place)."""
        ctrl = (self.cp, self.cs if cs is None else cs)
        run = (self.rp, int(self.n_ctrl), int(self.n_sub), float(self.plant_dt), float(self.box))
        return ctrl, (self.pp, self.dp, x, f), run


def vehicle(vc: VehicleConfig) -> Vehicle:
    """The physical vehicle of a config table (``[plant]`` or ``[nominal]``)."""
    fields = set(Vehicle.__dataclass_fields__)
    return Vehicle(**{k: v for k, v in vc.model_dump().items() if k in fields})


def pack_header(cfg: Config, att_ref_wn: float | None, att_ref_damping: float | None) -> np.ndarray:
    """The common controller header (control/common.py ``H_*``); ``att_ref_wn`` None: no attitude reference
    filter (``H_ATTF`` zero: a controller that is not a built-in one reports its own references)."""
    nominal = vehicle(cfg.nominal)  # the controller's model (scenarios/schema.py NominalConfig)
    h = np.zeros(cm.H_SIZE)
    h[cm.H_DT] = cfg.control_dt_s
    h[cm.H_QON] = 1.0 if cfg.quantizer.enabled else 0.0
    h[cm.H_QPLACE] = 0.0 if cfg.quantizer.placement == "channels" else 1.0
    h[cm.H_RHO] = cfg.quantizer.rho
    h[cm.H_UMIN] = cfg.quantizer.u_min
    h[cm.H_QTAB : cm.H_QTAB + QT_SIZE] = quantizer_table(cfg.quantizer.rho, cfg.quantizer.u_min)
    h[cm.H_U3MIN] = cfg.limits.u3_min
    h[cm.H_TILT] = cfg.limits.tilt_max_rad
    h[cm.H_U1MAX] = 4.0 * nominal.rotor_thrust_max / nominal.mass
    h[cm.H_U1MIN] = 4.0 * nominal.rotor_thrust_min / nominal.mass
    h[cm.H_G] = nominal.gravity
    if att_ref_wn is not None and att_ref_damping is not None:
        h[cm.H_ATTF : cm.H_ATTF + FP_SIZE] = filter_params(att_ref_wn, att_ref_damping, cfg.control_dt_s)
    h[cm.H_VEH : cm.H_VEH + P_SIZE] = nominal.pack()
    b, b2 = cfg.boundary, cfg.boundary2
    h[cm.H_BND1 : cm.H_BND1 + BP_SIZE] = boundary_params(
        kind=b.kind,
        Tc=b.tc_s,
        mu0=b.mu0,
        mue=b.mue,
        l=b.l,
        l_mu0=b.l_mu0,
        l_mue=b.l_mue,
        a=b.a,
        dt_k=b.dt_k_s,
        mu_star=b.mu_star,
        adapt=b.adapt,
        alpha=b.alpha,
        exp_final=b.exp_final,
    )
    h[cm.H_BND2 : cm.H_BND2 + BP_SIZE] = boundary_params(
        kind=b2.kind,
        Tc=b.tc_s,
        mu0=b2.mu0,
        mue=b2.mue,
        l=b.l,
        l_mu0=b.l_mu0,
        l_mue=b.l_mue,
        a=b.a,
        dt_k=b.dt_k_s,
        mu_star=min(b.mu_star, 0.5 * b2.mue),
        adapt=b2.adapt,
        alpha=b.alpha,
        exp_final=b2.mue,
    )
    h[cm.H_BSCALE1 : cm.H_BSCALE1 + 6] = b.scale
    h[cm.H_BSCALE2 : cm.H_BSCALE2 + 6] = b2.scale
    cm.pack_link_header(h, cfg)  # the link's trigger, the metric window (issue 15)
    return h


def plant_vector(cfg: Config) -> np.ndarray:
    """The true vehicle's packed parameters, with its fault and its sensor (plant/params.py, plant/sensing.py)."""
    pp = vehicle(cfg.plant).pack()
    pl = cfg.plant
    pp[P_FAULT_ROTOR] = pl.rotor_fault_index
    pp[P_FAULT_T] = pl.rotor_fault_time_s
    pp[P_FAULT_EFF] = pl.rotor_fault_effectiveness
    pp[P_MOTOR_TAU_DOWN] = pl.motor_tau_down_s
    pp[P_LAG_SPEED] = 1.0 if pl.motor_lag_on == "speed" else 0.0
    pp[P_CMD_DELAY] = command_delay_steps(cfg)
    pp[P_CMD_RING] = sensors.model_for(cfg).aux_size(cfg)  # after the sensor's state (initial_aux)
    pp[P_SENS : P_SENS + sn.SP_SIZE] = sensors.model_for(cfg).pack(cfg)
    return pp


latency_steps = sensors.latency_steps  # the position latency in whole control steps (plant/sensors.py)


def kalman(cfg: Config) -> bool:
    """Whether the flight stack's estimator runs (``sensor.kind = "mocap"``, ``sensor.estimator = "kalman"``)."""
    return sensors.model_for(cfg).code == sn.KIND_KALMAN


def command_delay_steps(cfg: Config) -> int:
    """The rotor commands' transport delay in whole control intervals (``plant.command_delay_s``, rounded)."""
    return int(round(cfg.plant.command_delay_s / cfg.control_dt_s))


def initial_aux(cfg: Config) -> np.ndarray:
    """The plant's auxiliary state: rotor forces at hover, then the sensor model's state (plant/sensors.py),
    then (with a transport delay of the commands) the commands' ring, filled with hover (plant/native.py
    ``delayed_commands``)."""
    n_sensor = sensors.model_for(cfg).aux_size(cfg)
    d = command_delay_steps(cfg)
    aux = np.zeros(n_sensor + command_ring_size(d))
    hover = vehicle(cfg.plant).hover_thrust_per_rotor
    aux[sn.AUX_F : sn.AUX_F + 4] = hover
    if d:
        ring = aux[n_sensor + 1 :].reshape(d + 1, 4)  # the command in effect, then the d slots
        ring[:] = hover
    return aux


def initial_state(cfg: Config) -> np.ndarray:
    """The 12-state initial condition of the [initial] table."""
    i = cfg.initial
    return np.array([*i.position, *i.euler, *i.velocity, *i.euler_rates], dtype=np.float64)


def pack(cfg: Config, controller: str | None, gains) -> Packed:
    """Pack config and gains for the compiled engine; ``controller`` None (no gains): the common header and
    state alone (:class:`Packed`), for a flight whose controller is not a registered one."""
    from blfquad.control import registry

    if controller is None:
        cp = pack_header(cfg, None, None)
        cs = cm.init_common_state(cp, cm.S_SIZE)
    else:
        spec = registry.get(controller)
        cp = spec.pack(pack_header(cfg, gains.att_ref_wn, gains.att_ref_damping), gains, cfg)
        cs = spec.init(cp)
    # RotorPy integrates each control interval itself: plant_dt_s does not act there
    n_sub = int(round(cfg.control_dt_s / cfg.plant_dt_s)) if cfg.plant.backend == "native" else 1
    plant_dt = cfg.control_dt_s / n_sub
    n_ctrl = int(round(cfg.duration_s / cfg.control_dt_s))
    return Packed(
        cid=None if controller is None else registry.IDS[controller],
        cp=cp,
        cs=cs,
        pp=plant_vector(cfg),
        dp=pack_disturbance_table(cfg.disturbance),
        # a callable reference: tabulated at the engine's own sample times k * (plant_dt * n_sub)
        rp=pack_reference_table(cfg.reference, n_ctrl + 1, plant_dt * n_sub),
        x0=initial_state(cfg),
        f0=initial_aux(cfg),
        n_ctrl=n_ctrl,
        n_sub=n_sub,
        plant_dt=plant_dt,
        box=cfg.limits.box_m,
    )
