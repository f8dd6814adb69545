# Type stubs of the artrack package (the compiled _artrack and __init__.py). Parameter names and
# defaults are those inspect.signature reads at run time (tests/python/test_api.py checks).
import os
from typing import Any, Callable, Literal, Mapping, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str
__all__: list[str]

ArrayLike = npt.ArrayLike
FloatArray = npt.NDArray[np.float64]
Image = npt.NDArray[np.uint8]
PathLike = Union[str, os.PathLike[str]]
CameraLike = Union["Camera", npt.ArrayLike, Sequence[float]]
PoseStart = Union["PoseResult", tuple[npt.ArrayLike, npt.ArrayLike]]

class Camera:
    fx: float
    fy: float
    cx: float
    cy: float
    @property
    def dist(self) -> list[float]: ...
    @property
    def K(self) -> FloatArray: ...
    @property
    def has_distortion(self) -> bool: ...
    def __init__(self, fx: float, fy: float, cx: float = 0.0, cy: float = 0.0,
                 dist: ArrayLike | None = None) -> None: ...
    @staticmethod
    def from_file(path: str) -> tuple[Camera, int, int]: ...
    @staticmethod
    def from_matrix(K: ArrayLike, dist: ArrayLike | None = None) -> Camera: ...
    def normalized_from_pixel(self, pixels: ArrayLike) -> FloatArray: ...
    def pixel_from_normalized(self, normalized: ArrayLike) -> FloatArray: ...
    def project(self, points: ArrayLike) -> FloatArray: ...

class PoseResult:
    status: str
    method: str
    message: str
    iterations: int
    points_used: int
    assignment: list[int]
    bases_tried: int
    ambiguous: bool
    @property
    def ok(self) -> bool: ...
    @property
    def R(self) -> FloatArray | None: ...
    @property
    def t(self) -> FloatArray | None: ...
    @property
    def rvec(self) -> FloatArray | None: ...
    @property
    def objective(self) -> float | None: ...
    @property
    def residual_rms(self) -> float | None: ...
    @property
    def residual_px(self) -> float | None: ...
    @property
    def deformation(self) -> float | None: ...
    @property
    def predicted_error(self) -> float | None: ...
    @property
    def false_alarms(self) -> float | None: ...
    @property
    def alternative(self) -> PoseResult | None: ...

class TagDetection:
    family: str
    id: int
    hamming: int
    decision_margin: float
    corners: FloatArray
    center: FloatArray
    pose: PoseResult | None
    @property
    def tag_id(self) -> int: ...
    @property
    def tag_family(self) -> str: ...
    @property
    def pose_R(self) -> FloatArray | None: ...
    @property
    def pose_t(self) -> FloatArray | None: ...

class Detector:
    def __init__(self, family: str = "tag36h11", *, quad_decimate: float = 2.0,
                 quad_sigma: float = 0.0, detector_threads: int = 1, refine_edges: bool = True,
                 decode_sharpening: float = 0.25, max_hamming: int = 1,
                 refine_corners: bool = True, families: str | None = None,
                 nthreads: int | None = None) -> None: ...
    @property
    def options(self) -> dict[str, Any]: ...
    @property
    def family(self) -> str: ...
    def detect(self, image: Image, camera: CameraLike | None = None,
               tag_size: float | Mapping[int, float] | None = None, *,
               estimate_tag_pose: bool | None = None,
               camera_params: Sequence[float] | None = None) -> list[TagDetection]: ...

class FramePose:
    frame: int
    time_s: float | None
    target: str
    status: str
    method: str
    R: FloatArray | None
    t: FloatArray | None
    rvec: FloatArray | None
    rms_px: float | None
    points: int
    track: str
    predicted_error: float | None
    confidence: float | None
    def __init__(self, row: Mapping[str, Any]) -> None: ...
    @property
    def ok(self) -> bool: ...

class Tracker:
    def __init__(self, calib: PathLike | CameraLike, scene: PathLike, *,
                 family: str | None = None, quad_decimate: float = 2.0, quad_sigma: float = 0.0,
                 detector_threads: int = 1, refine_edges: bool = True,
                 decode_sharpening: float = 0.25, max_hamming: int = 1,
                 refine_corners: bool = True, guided_detection: bool = True,
                 full_scan_every: int = 10, assumed_noise_px: float = 0.0) -> None: ...
    def track(self, frame: Image, time_s: float | None = None) -> list[FramePose]: ...
    @property
    def camera(self) -> Camera: ...
    @property
    def frames(self) -> int: ...
    @property
    def family(self) -> str: ...
    @property
    def target_names(self) -> list[str]: ...

def solve(object: ArrayLike, image: ArrayLike, camera: CameraLike | None = None,
          method: str = "auto", **options: Any) -> PoseResult: ...
def posit(object: ArrayLike, image: ArrayLike, camera: CameraLike | None = None,
          warm_start: PoseStart | None = None, max_iterations: int = 100,
          stop: Literal["epsilon", "quantized"] = "epsilon",
          epsilon: float = 1e-09) -> PoseResult: ...
def npl(object: ArrayLike, image: ArrayLike, camera: CameraLike | None = None,
        assumed_noise_px: float = 0.0, max_linear_points: int = 8) -> PoseResult: ...
def oi(object: ArrayLike, image: ArrayLike, camera: CameraLike | None = None,
       initial: PoseStart | None = None, weighting: Literal["depth", "none"] = "depth",
       max_iterations: int = 100, tolerance: float = 0.001) -> PoseResult: ...
def planar(object: ArrayLike, image: ArrayLike, camera: CameraLike | None = None,
           refine: bool = False) -> tuple[PoseResult, list[PoseResult]]: ...
def nll(object_lines: ArrayLike, image_lines: ArrayLike, camera: CameraLike | None = None,
        refine: bool = False) -> PoseResult: ...
def match_points(object: ArrayLike, image: ArrayLike, camera: CameraLike | None = None,
                 prior: PoseStart | None = None, gate_px: float = 0.0,
                 confirm: int = 5) -> PoseResult: ...
def solve_json(text: str) -> tuple[int, str, str]: ...

class Error(Exception): ...
class BadInputError(Error, ValueError): ...
class RunError(Error, RuntimeError): ...
class Cancelled(Error): ...

class OverlayResult:
    poses: list[FramePose]
    timing: dict[str, Any]
    summary: dict[str, Any]
    targets: dict[str, Any]
    files: list[str]
    def __init__(self, rows: Sequence[Mapping[str, Any]], timing_text: str,
                 files: list[str]) -> None: ...
    def target_names(self) -> list[str]: ...
    def trajectory(self, target: str) -> dict[str, np.ndarray]: ...
    def write_tum(self, path: PathLike, target: str) -> None: ...

def write_tum(path: PathLike, time_s: ArrayLike, R: ArrayLike, t: ArrayLike,
              target: str = "target") -> None: ...
def overlay(video: PathLike | None = None, calib: PathLike | None = None,
            scene: PathLike | None = None, out: PathLike = "out/overlay.mp4",
            poses: PathLike | None = None, timing: PathLike | None = None,
            tum: PathLike | None = None, frames: str | tuple[int | None, int | None] | None = None,
            progress: Callable[[int, int | None], bool | None] | None = None,
            **options: Any) -> OverlayResult: ...
