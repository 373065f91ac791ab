"""What a controller is to the rest of blfquad: one :class:`ControllerSpec`, exported by its module.

A controller module defines its gains model (pydantic, a subclass of ``scenarios.fields.Strict``), ``pack``
(gains -> its flat parameter vector ``cp``, after the common header of control/common.py), ``init`` (``cp`` ->
a fresh state vector ``cs``), and a numba ``@njit`` ``step(t, meas, ref, cp, cs, out)``; then exports
``SPEC = ControllerSpec(...)``. ``control/registry.py`` registers the built-in ones, one line each; a user's
controller registers with ``registry.register(SPEC)``. The config's gains tables, the CLI's choices, the
compiled engine (one per controller, simulation/engine.py) and the figures' colours are all read from the specs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from blfquad.layout import Layout

if TYPE_CHECKING:
    from pydantic import BaseModel

    from blfquad.scenarios.schema import Config


@dataclass(frozen=True)
class Start:
    """What a preflight check sees before the flight: the common header (control/common.py ``H_*``) the
    controller is packed with, the initial state ``x0`` (12) and the reference at t = 0 (scenarios/reference.py,
    ``REF_SIZE``)."""

    header: np.ndarray
    x0: np.ndarray
    ref0: np.ndarray


Pack = Callable[[np.ndarray, "BaseModel", "Config"], np.ndarray]
"""``pack(header, gains, cfg) -> cp``: the flat parameter vector, starting with ``header``."""
Init = Callable[[np.ndarray], np.ndarray]
"""``init(cp) -> cs``: a fresh state vector (control/common.py ``init_common_state`` sizes the common part)."""
Preflight = Callable[["Config", "BaseModel", Start], None]
"""``preflight(cfg, gains, start)``: raises ``blfquad.errors.ConfigError`` naming the key when the flight
cannot start (for example an initial error outside a barrier the law needs)."""


@dataclass(frozen=True)
class ControllerSpec:
    """One controller, as the registry, the config, the engine and the figures know it.

    ``step`` is a numba ``@njit`` function ``step(t, meas, ref, cp, cs, out) -> None`` that writes the rotor
    force commands and the logged quantities into ``out`` (control/common.py ``OUT_*``). ``cache`` says whether
    its compiled engine may be cached on disk: True for the built-in controllers (the cache is keyed on the
    package's sources), False by default for a user's, whose source the cache key does not cover.
    ``barrier``: the controller's laws are undefined outside its barriers (its preflight checks the start).
    ``compile_s``: about how long its engine takes to compile (the line printed while it does).
    ``params`` and ``state``: the layouts (blfquad/layout.py) of the last blocks of its parameter and state
    vectors, so that ``cp`` has ``params.end`` doubles and ``cs`` ``state.end`` (a controller without a block of
    its own names the common header's); optional for a user's controller, checked for the built-in ones
    (tests/test_controller_contract.py).
    """

    name: str
    summary: str
    gains: type[BaseModel]
    pack: Pack
    init: Init
    step: Callable
    preflight: Preflight | None = None
    colour: str = "tab:gray"
    barrier: bool = False
    compile_s: float = 20.0
    cache: bool = False
    params: Layout | None = None
    state: Layout | None = None

    @property
    def ident(self) -> str:
        """The name as an identifier, for the compiled kernels' names (``fls-pid`` -> ``fls_pid``)."""
        return self.name.replace("-", "_")
