"""Type stubs of the PyO3 extension ``hyperfix._core`` (private; see the public wrappers)."""

from typing import Final, Literal, TypedDict

import numpy as np
import numpy.typing as npt

__all__ = [
    "LOSSES",
    "METHODS",
    "SPEED_OF_SOUND_DEFAULT",
    "STATUS_NAMES",
    "InputError",
    "__version__",
    "average_tdoa",
    "crb",
    "locate_batch",
    "minimal_reference",
    "speed_of_sound",
]
__version__: Final[str]
STATUS_NAMES: Final[list[str]]
METHODS: Final[list[str]]
LOSSES: Final[list[str]]
SPEED_OF_SOUND_DEFAULT: Final[float]

class InputError(ValueError):
    """Malformed input: the message names what is wrong and where."""

class _Batch(TypedDict):
    position: npt.NDArray[np.float64]
    covariance: npt.NDArray[np.float64]
    cost: npt.NDArray[np.float64]
    status: npt.NDArray[np.uint8]
    iterations: npt.NDArray[np.int64]
    n_used: npt.NDArray[np.int64]
    n_candidates: npt.NDArray[np.int64]
    notes: list[str]
    residuals: npt.NDArray[np.float64]

class _Averaged(TypedDict):
    sensors: npt.NDArray[np.int64]
    v: npt.NDArray[np.float64]

class _Crb(TypedDict):
    matrix: npt.NDArray[np.float64]
    rmse: float
    axes: npt.NDArray[np.float64]
    directions: npt.NDArray[np.float64]
    status: str

def locate_batch(
    sensors: npt.NDArray[np.float64],
    offsets: npt.NDArray[np.int64],
    i: npt.NDArray[np.int64],
    j: npt.NDArray[np.int64],
    z: npt.NDArray[np.float64],
    *,
    scores: npt.NDArray[np.float64] | None = None,
    method: str = "ml",
    loss: str = "l2",
    loss_scale: float | None = None,
    reference: int | None = None,
    noise: str = "pairs",
    sigma: float | None = None,
    formulation: str = "pairs",
    starts: npt.NDArray[np.float64] | None = None,
    max_iterations: int = 100,
    threads: int | None = None,
) -> _Batch: ...
def average_tdoa(
    n_sensors: int,
    i: npt.NDArray[np.int64],
    j: npt.NDArray[np.int64],
    z: npt.NDArray[np.float64],
    *,
    weights: npt.NDArray[np.float64] | None = None,
) -> _Averaged: ...
def minimal_reference(
    sensors: npt.NDArray[np.float64], d: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]: ...
def crb(
    sensors: npt.NDArray[np.float64],
    source: npt.NDArray[np.float64],
    sigma: float,
    *,
    noise: Literal["pairs", "arrivals"] | str = "pairs",
    pairs: npt.NDArray[np.int64] | None = None,
) -> _Crb: ...
def speed_of_sound(celsius: float) -> float: ...
