"""Type stubs of the eigenskill module (the C++ extension eigenskill._eigenskill)."""
from typing import Any, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str
has_sim: bool  # False: built with -DEIGENSKILL_SIM=OFF (no Cell)

ImageArray = npt.NDArray[Union[np.uint8, np.float32]]  # (H, W) or (H, W, C)

class Error(RuntimeError): ...
class OptionError(Error): ...
class ImageError(Error): ...
class DatasetError(Error): ...
class ModelFileError(Error): ...
class NumericalError(Error): ...
class SimError(Error): ...

class Prediction:
    status: str  # ok | outside_trained_region | unfamiliar_pattern | bad_input
    reason: str
    action: npt.NDArray[np.float64]
    components: npt.NDArray[np.float64]
    residual: float
    distance: float
    refused_by: str  # residual | distance, when the status is unfamiliar_pattern
    outside: list[int]
    @property
    def action_dict(self) -> dict[str, float]: ...
    @property
    def ok(self) -> bool: ...

class Eigenspace:
    mean: npt.NDArray[np.float32]
    eigenvectors: npt.NDArray[np.float32]
    eigenvalues: npt.NDArray[np.float32]
    spectrum: npt.NDArray[np.float64]
    explained_variance_ratio: npt.NDArray[np.float64]
    total_variance: float
    solver: str
    components: int
    dim: int
    def project(self, pattern: npt.ArrayLike) -> npt.NDArray[np.float32]: ...
    def reconstruct(self, components: npt.ArrayLike) -> npt.NDArray[np.float32]: ...
    def residual(self, pattern: npt.ArrayLike) -> float: ...

class BsplineController:
    knots: list[list[float]]
    orders: list[int]
    grid: list[int]
    control_vertices: npt.NDArray[np.float64]
    rules: int
    def term_indices(self, rule: int) -> list[int]: ...
    def evaluate(self, components: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def rules_text(self, input_names: Sequence[str] = ..., output_names: Sequence[str] = ..., max_rules: int = 50) -> str: ...

class SkillModel:
    @staticmethod
    def load(path: str) -> "SkillModel": ...
    @staticmethod
    def fit(
        data: Optional[str] = None,
        *,
        images: Optional[Union[npt.ArrayLike, Sequence[npt.ArrayLike]]] = None,
        outputs: Optional[Union[npt.ArrayLike, dict[str, npt.ArrayLike], Sequence[str]]] = None,
        inputs: Optional[Union[npt.ArrayLike, Sequence[str]]] = None,
        output_names: Optional[Sequence[str]] = None,
        input_names: Optional[Sequence[str]] = None,
        units: Optional[Sequence[str]] = None,
        check: Union[str, bool, None] = None,  # frames off the design that state the figures (train --check); None: data/check if it exists; False: k-fold
        # the train command's options (eigenskill.option_table()), with its defaults:
        components: Union[int, str] = "auto",
        controller: str = "bspline",
        order: int = 3,
        basis: Sequence[int] = (),
        solver: str = "auto",
        streaming: bool = False,
        fit: str = "lsq",
        adapt_knots: bool = False,
        knot_passes: int = 3,
        quantile_knots: bool = False,
        max_flops: float = 2e+12,
        epochs: int = 2000,
        rate: float = 0.5,
        rate_decay: float = 0.01,
        batch: bool = False,
        smoothness: Union[str, float] = "auto",
        scenarios: Sequence[float] = (),
        scenario_outputs: Sequence[str] = (),
        folds: int = 5,
        input_weight: float = 1,
        roi: str = "",
        resize: str = "",
        filter: str = "none",
        colour: bool = False,
        balance: bool = False,
        c: float = 1,
        knot_margin: float = 0.05,
        domain: str = "",
        auto: bool = False,
        neighbours: int = 4,
        unfamiliar_factor: float = 1,
        novelty_components: int = 20,
        novelty_folds: int = 5,
        projection: str = "auto",
        power_iterations: int = 7,
        gha_epochs: int = 150,
        seed: int = 1,
    ) -> "SkillModel": ...
    def save(self, path: str) -> None: ...
    def predict(self, images: Any = None, values: Optional[Sequence[float]] = None) -> Prediction: ...
    def predict_batch(self, images: Any = None, values: Optional[npt.ArrayLike] = None) -> dict[str, Any]: ...
    def evaluate(self, data: str) -> dict[str, Any]: ...
    outputs: list[str]
    units: list[str]
    inputs: list[str]
    image_columns: list[str]
    controller_kind: str
    components: int  # n: the eigenvectors the controller uses (the eigenspace may hold more, for novelty)
    novelty: dict[str, Any]
    eigenspace: Optional[Eigenspace]
    controller: Optional[BsplineController]
    training_projections: npt.NDArray[np.float64]
    training_outputs: npt.NDArray[np.float64]
    fit_summary: dict[str, Any]
    report: str

def option_table() -> list[dict[str, str]]: ...
def set_online_threads(threads: int, *, spin_us: float = 1000.0) -> None: ...
def online_threads() -> int: ...

class Frame:
    images: list[npt.NDArray[np.uint8]]
    values: npt.NDArray[np.float64]
    image: Optional[npt.NDArray[np.uint8]]

class Cell:
    def __init__(
        self,
        scenario: str = "grasp",
        *,
        scene: str = "",
        camera: str = "",
        body: str = "",
        noise: float = 0.0,
        light_jitter: float = 0.0,
        actuation_noise: float = 0.0,
        screw_turn: float = 20.0,
        rgb: bool = False,
        seed: int = 1,
        dof: Sequence[str] = (),  # grasp: any of x, y, z, roll, pitch, theta (default x, y, theta)
        range: Sequence[float] = (),  # ±range per axis in mm / deg (default: the axes')
    ) -> None: ...
    def sense(self) -> Frame: ...
    def move(self, correction: npt.ArrayLike) -> None: ...
    def confirm(self) -> Optional[bool]: ...
    def pose_error(self) -> npt.NDArray[np.float64]: ...
    def set_displacement(self, displacement: npt.ArrayLike) -> None: ...
    displacement: npt.NDArray[np.float64]
    def establish_contact(self) -> float: ...
    def screw_in_hole(self) -> bool: ...
    def wrist(self) -> npt.NDArray[np.float64]: ...
    scenario: str
    spec: dict[str, Any]
    def collect(
        self, folder: str, *, grid: Sequence[int] = (), samples: int = 0, range_scale: float = 1.0, with_ft: bool = True, seed: int = 1,
        overwrite: bool = False, design: str = "auto", resume: bool = False
    ) -> int: ...

class RobotProgram:
    """A robot behind the line protocol of docs/robot-adapter.md (a Cell for run_servo and collect)."""
    def __init__(
        self, command: str, *, model: Optional[SkillModel] = None, dof: Sequence[str] = (), units: Sequence[str] = (),
        timeout: float = 30.0
    ) -> None: ...
    def close(self) -> None: ...
    def start(self, trial: int) -> None: ...
    def goal(self) -> None: ...
    def sense(self) -> Frame: ...
    def move(self, correction: npt.ArrayLike) -> None: ...
    version: int
    images: int
    inputs: list[str]
    knows_truth: bool

def collect(
    robot: Any,
    folder: str,
    *,
    dof: Sequence[str],
    range: Sequence[float],
    grid: Sequence[int] = (),
    samples: int = 0,
    design: str = "auto",
    seed: int = 1,
    units: Sequence[str] = (),
    inputs: Sequence[str] = (),
    images: int = 1,
    overwrite: bool = False,
    resume: bool = False,
) -> dict[str, Any]: ...

def run_servo(
    model: SkillModel,
    cell: Any,
    *,
    tolerance: Optional[npt.ArrayLike] = None,
    max_steps: int = 20,
    gain: float = 1.0,
    stop_fraction: float = 1.0,
    confirm: bool = True,
    keep_frames: bool = False,
) -> dict[str, Any]: ...
