"""blfquad: finite-time adaptive quantized BLF control of a quadrotor (reference implementation and bench).

Quick start::

    import blfquad
    res = blfquad.simulate("paper", controller="ftaqc")
    print(res.status, res.metrics["x"])
    res.plot("overview.png")
"""

__version__ = "0.1.0"

from blfquad.scenarios.loader import ConfigError, build_config  # noqa: E402
from blfquad.simulation.result import Result  # noqa: E402
from blfquad.simulation.runner import simulate  # noqa: E402

__all__ = ["ConfigError", "Result", "__version__", "build_config", "simulate"]
