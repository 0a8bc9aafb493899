"""hyperfix: where things are, from time differences of arrival.

A Rust core (``hyperfix._core``) with a numpy front: closed-form and ML multilateration of one
source per frame from any set of TDOA pairs, Cramér-Rao bounds, file I/O and a CLI (``hyperfix``).

Conventions: positions in metres, arrays ``(N, D)`` with ``D`` = 2 or 3; a measurement
``(i, j, z)`` means ``z = ||r_i - s|| - ||r_j - s||`` (m) ``= c (t_i - t_j)``, ``tau = z / c`` (s).

Examples
--------
>>> import numpy as np, hyperfix
>>> sc = hyperfix.simulate(frames=20, sigma=0.01, seed=3)
>>> res = hyperfix.locate(sc.sensors, sc.tdoa, method="ml")
>>> bool(res.ok.all()), hyperfix.evaluate(res, sc.truth).within
(True, 100.0)
"""

from hyperfix._core import InputError, __version__
from hyperfix.crb import crb
from hyperfix.locate import (
    FORMULATIONS,
    LOSSES,
    METHODS,
    NOISE_MODELS,
    STATUS_NAMES,
    average_tdoa,
    locate,
    locate_frame,
    minimal_reference,
    speed_of_sound,
)
from hyperfix.results import (
    AveragedTdoa,
    CrbResult,
    Estimate,
    EstimateTable,
    Evaluation,
    LocateResult,
    SensorTable,
    TdoaTable,
    TruthTable,
    evaluate,
)
from hyperfix.simulate import Scene, simulate

__all__ = [
    "FORMULATIONS",
    "LOSSES",
    "METHODS",
    "NOISE_MODELS",
    "STATUS_NAMES",
    "AveragedTdoa",
    "CrbResult",
    "Estimate",
    "EstimateTable",
    "Evaluation",
    "InputError",
    "LocateResult",
    "Scene",
    "SensorTable",
    "TdoaTable",
    "TruthTable",
    "__version__",
    "average_tdoa",
    "crb",
    "evaluate",
    "locate",
    "locate_frame",
    "minimal_reference",
    "simulate",
    "speed_of_sound",
]
