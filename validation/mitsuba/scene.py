"""Read a shapecube scene TOML (CONVENTIONS.md section 7 plus the renderer's extensions).

This module only parses and validates the scene and derives the quantities both renderers
must agree on (camera frame, Sun direction, centre of mass). It does not import Mitsuba, so
it can be tested and used by the driver scripts without the virtual environment.

Every key is checked: an unknown key, a missing required key or a value of the wrong type
raises ``SceneError`` naming the file and the key.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


class SceneError(Exception):
    """A scene file that cannot be read or is not a valid shapecube scene."""


TOP_KEYS = {"name", "seed", "units", "camera", "sun", "body", "render", "sensor"}
CAMERA_KEYS = {"resolution", "fov_deg", "position", "look_at", "look_at_com", "up"}
SUN_KEYS = {"direction", "phase_deg", "azimuth_deg", "irradiance", "angular_radius_deg"}
BODY_KEYS = {"mesh", "sphere", "ellipsoid", "brdf", "smooth_normals"}
RENDER_KEYS = {"spp", "max_bounces"}
BRDF_KEYS = {
    "lambert": {"model", "albedo"},
    "lommel_seeliger": {"model", "albedo"},
    "mcewen": {"model", "albedo"},
    "principled": {"model", "base_color", "albedo", "roughness", "metallic", "specular"},
}


@dataclass
class Camera:
    """Pinhole camera of CONVENTIONS section 1 (OpenCV axes: x right, y down, z forward)."""

    width: int
    height: int
    fov_deg: float
    position: np.ndarray
    look_at: np.ndarray
    up: np.ndarray
    x: np.ndarray = field(init=False)
    y: np.ndarray = field(init=False)
    z: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        z = self.look_at - self.position
        if np.linalg.norm(z) == 0.0:
            raise SceneError("camera position equals look_at")
        z = z / np.linalg.norm(z)
        x = np.cross(z, self.up)
        if np.linalg.norm(x) < 1e-12:
            raise SceneError("camera up is parallel to the viewing direction")
        x = x / np.linalg.norm(x)
        self.z, self.x, self.y = z, x, np.cross(z, x)

    @property
    def f_px(self) -> float:
        """Focal length in pixels: (W/2) / tan(fov/2), fov the full horizontal field."""
        return (self.width / 2.0) / math.tan(math.radians(self.fov_deg) / 2.0)

    def project(self, p: np.ndarray) -> tuple[float, float]:
        """Continuous image coordinates (u, v) of a world point (CONVENTIONS section 1)."""
        d = p - self.position
        X, Y, Z = float(d @ self.x), float(d @ self.y), float(d @ self.z)
        return (self.width / 2.0 + self.f_px * X / Z, self.height / 2.0 + self.f_px * Y / Z)


@dataclass
class Body:
    """The body: exactly one of a mesh file, a sphere or an axis-aligned ellipsoid."""

    kind: str  # "mesh" | "sphere" | "ellipsoid"
    mesh_path: Path | None
    radii: np.ndarray | None  # sphere: [r, r, r]
    center: np.ndarray | None
    brdf: dict
    smooth_normals: bool


@dataclass
class Scene:
    """A validated scene with everything both renderers must agree on."""

    path: Path
    name: str
    seed: int
    camera: Camera
    sun_direction: np.ndarray  # unit, from the body toward the Sun, world frame
    irradiance: float
    body: Body
    spp: int
    max_bounces: int
    com_world: np.ndarray


def _vec3(tbl: dict, key: str, where: str) -> np.ndarray:
    v = tbl[key]
    if not (isinstance(v, list) and len(v) == 3 and all(isinstance(c, (int, float)) for c in v)):
        raise SceneError(f"{where}.{key} must be an array of 3 numbers, got {v!r}")
    return np.array([float(c) for c in v])


def _num(tbl: dict, key: str, where: str, default: float | None = None) -> float:
    if key not in tbl:
        if default is None:
            raise SceneError(f"{where}.{key} is required")
        return default
    v = tbl[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SceneError(f"{where}.{key} must be a number, got {v!r}")
    return float(v)


def _check_keys(tbl: dict, allowed: set[str], where: str) -> None:
    if not isinstance(tbl, dict):
        raise SceneError(f"{where} must be a table")
    unknown = sorted(set(tbl) - allowed)
    if unknown:
        raise SceneError(f"unknown key(s) in {where}: {', '.join(unknown)}")


def read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (N×3) and triangles (M×3, 0-based) of a Wavefront OBJ; polygons are fanned."""
    verts: list[list[float]] = []
    faces: list[list[int]] = []
    try:
        text = path.read_text()
    except OSError as e:
        raise SceneError(f"cannot read mesh {path}: {e}") from e
    for lineno, line in enumerate(text.splitlines(), 1):
        parts = line.split()
        if not parts:
            continue
        try:
            if parts[0] == "v":
                verts.append([float(c) for c in parts[1:4]])
            elif parts[0] == "f":
                idx = []
                for tok in parts[1:]:
                    i = int(tok.split("/")[0])
                    idx.append(i - 1 if i > 0 else len(verts) + i)
                for k in range(1, len(idx) - 1):
                    faces.append([idx[0], idx[k], idx[k + 1]])
        except ValueError as e:
            raise SceneError(f"{path}:{lineno}: malformed OBJ line: {line.strip()!r}") from e
    if not verts or not faces:
        raise SceneError(f"{path}: no vertices or faces")
    v = np.array(verts, dtype=np.float64)
    f = np.array(faces, dtype=np.int64)
    if f.min() < 0 or f.max() >= len(v):
        raise SceneError(f"{path}: face index out of range")
    return v, f


def mesh_volume_centroid(v: np.ndarray, f: np.ndarray) -> tuple[float, np.ndarray]:
    """Signed volume and volume centroid of a closed triangle mesh (signed tetrahedra)."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    vol6 = np.einsum("ij,ij->i", a, np.cross(b, c))
    volume = vol6.sum() / 6.0
    if abs(volume) < 1e-300:
        raise SceneError("mesh has zero volume")
    centroid = ((a + b + c) * vol6[:, None]).sum(axis=0) / (4.0 * vol6.sum())
    return float(volume), centroid


def sun_from_phase(cam: Camera, phase_deg: float, azimuth_deg: float) -> np.ndarray:
    """CONVENTIONS section 2: s = cos α·(−z) + sin α·(cos az·x − sin az·y)."""
    a, az = math.radians(phase_deg), math.radians(azimuth_deg)
    s = math.cos(a) * (-cam.z) + math.sin(a) * (math.cos(az) * cam.x - math.sin(az) * cam.y)
    return s / np.linalg.norm(s)


def load_scene(path: str | Path) -> Scene:
    """Parse and validate a scene file; errors name the file."""
    path = Path(path)
    try:
        try:
            doc = tomllib.loads(path.read_text())
        except OSError as e:
            raise SceneError(f"cannot read: {e}") from e
        except tomllib.TOMLDecodeError as e:
            raise SceneError(f"invalid TOML: {e}") from e
        return _build(path, doc)
    except SceneError as e:
        raise SceneError(f"{path}: {e}") from None


def _build(path: Path, doc: dict) -> Scene:
    _check_keys(doc, TOP_KEYS, "the scene")
    for t in ("camera", "sun", "body"):
        if t not in doc:
            raise SceneError(f"[{t}] is required")
    name = doc.get("name", path.stem)
    if not isinstance(name, str) or not name:
        raise SceneError("name must be a non-empty string")
    seed = doc.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise SceneError(f"seed must be a non-negative integer, got {seed!r}")

    c = doc["camera"]
    _check_keys(c, CAMERA_KEYS, "[camera]")
    res = c.get("resolution")
    if not (isinstance(res, list) and len(res) == 2 and all(isinstance(r, int) and r > 0 for r in res)):
        raise SceneError(f"[camera].resolution must be [W, H] positive integers, got {res!r}")
    fov = _num(c, "fov_deg", "[camera]")
    if not 0.0 < fov < 180.0:
        raise SceneError(f"[camera].fov_deg must be in (0, 180), got {fov}")
    if "position" not in c:
        raise SceneError("[camera].position is required")
    position = _vec3(c, "position", "[camera]")
    up = _vec3(c, "up", "[camera]") if "up" in c else np.array([0.0, 0.0, 1.0])
    look_at_com = c.get("look_at_com", False)
    if not isinstance(look_at_com, bool):
        raise SceneError("[camera].look_at_com must be true or false")
    if look_at_com == ("look_at" in c):
        raise SceneError("[camera] needs exactly one of look_at or look_at_com = true")

    b = doc["body"]
    _check_keys(b, BODY_KEYS, "[body]")
    shapes = [k for k in ("mesh", "sphere", "ellipsoid") if k in b]
    if len(shapes) != 1:
        raise SceneError("[body] needs exactly one of mesh, sphere, ellipsoid")
    smooth = b.get("smooth_normals", False)
    if not isinstance(smooth, bool):
        raise SceneError("[body].smooth_normals must be true or false")
    kind = shapes[0]
    mesh_path = radii = center = None
    if kind == "mesh":
        if not isinstance(b["mesh"], str):
            raise SceneError("[body].mesh must be a path string")
        mesh_path = (path.parent / b["mesh"]).resolve()
        if not mesh_path.is_file():
            raise SceneError(f"mesh file not found: {mesh_path}")
        v, f = read_obj(mesh_path)
        volume, com = mesh_volume_centroid(v, f)
        if volume < 0:
            raise SceneError(f"{mesh_path}: negative signed volume (faces wind inward)")
    elif kind == "sphere":
        s = b["sphere"]
        _check_keys(s, {"radius", "center"}, "[body].sphere")
        r = _num(s, "radius", "[body].sphere")
        if r <= 0:
            raise SceneError("[body].sphere.radius must be positive")
        radii = np.array([r, r, r])
        center = _vec3(s, "center", "[body].sphere") if "center" in s else np.zeros(3)
        com = center
    else:
        e = b["ellipsoid"]
        _check_keys(e, {"radii", "center"}, "[body].ellipsoid")
        radii = _vec3(e, "radii", "[body].ellipsoid")
        if (radii <= 0).any():
            raise SceneError("[body].ellipsoid.radii must be positive")
        center = _vec3(e, "center", "[body].ellipsoid") if "center" in e else np.zeros(3)
        com = center

    brdf = b.get("brdf")
    if not isinstance(brdf, dict) or "model" not in brdf:
        raise SceneError("[body].brdf = { model = ... } is required")
    model = brdf["model"]
    if model not in BRDF_KEYS:
        raise SceneError(f"unknown brdf model {model!r} (known: {', '.join(sorted(BRDF_KEYS))})")
    _check_keys(brdf, BRDF_KEYS[model], "[body].brdf")
    out_brdf: dict = {"model": model}
    if model == "principled":
        if ("base_color" in brdf) == ("albedo" in brdf):
            raise SceneError("[body].brdf (principled) needs exactly one of base_color or albedo")
        bc = brdf.get("base_color", brdf.get("albedo"))
        if isinstance(bc, list):
            if len(bc) != 3 or len({float(x) for x in bc}) != 1:
                raise SceneError("[body].brdf.base_color must be grey (a number or [c, c, c])")
            bc = bc[0]
        out_brdf["base_color"] = _num({"base_color": bc}, "base_color", "[body].brdf")
        out_brdf["roughness"] = _num(brdf, "roughness", "[body].brdf", 0.5)
        out_brdf["metallic"] = _num(brdf, "metallic", "[body].brdf", 0.0)
        out_brdf["specular"] = _num(brdf, "specular", "[body].brdf", 0.5)
    else:
        out_brdf["albedo"] = _num(brdf, "albedo", "[body].brdf")
    for k, val in out_brdf.items():
        if k != "model" and not 0.0 <= val <= 1.0:
            raise SceneError(f"[body].brdf.{k} must be in [0, 1], got {val}")

    look_at = com if look_at_com else _vec3(c, "look_at", "[camera]")
    cam = Camera(res[0], res[1], fov, position, np.asarray(look_at, float), up)

    s = doc["sun"]
    _check_keys(s, SUN_KEYS, "[sun]")
    if ("direction" in s) == ("phase_deg" in s):
        raise SceneError("[sun] needs exactly one of direction or phase_deg")
    if "direction" in s:
        if "azimuth_deg" in s:
            raise SceneError("[sun].azimuth_deg goes with phase_deg, not direction")
        d = _vec3(s, "direction", "[sun]")
        if np.linalg.norm(d) == 0:
            raise SceneError("[sun].direction must be non-zero")
        sun = d / np.linalg.norm(d)
    else:
        sun = sun_from_phase(cam, _num(s, "phase_deg", "[sun]"), _num(s, "azimuth_deg", "[sun]", 0.0))
    irradiance = _num(s, "irradiance", "[sun]", 1.0)
    if irradiance < 0:
        raise SceneError("[sun].irradiance must be non-negative")
    if _num(s, "angular_radius_deg", "[sun]", 0.0) != 0.0:
        raise SceneError("[sun].angular_radius_deg > 0 (extended Sun) has no Mitsuba counterpart here")

    r = doc.get("render", {})
    _check_keys(r, RENDER_KEYS, "[render]")
    spp = r.get("spp", 64)
    mb = r.get("max_bounces", 3)
    if not isinstance(spp, int) or isinstance(spp, bool) or spp < 1:
        raise SceneError(f"[render].spp must be a positive integer, got {spp!r}")
    if not isinstance(mb, int) or isinstance(mb, bool) or mb < 1:
        raise SceneError(f"[render].max_bounces must be an integer >= 1, got {mb!r}")
    if "sensor" in doc and not isinstance(doc["sensor"], dict):
        raise SceneError("[sensor] must be a table")
    # [sensor] only shapes the PNG; the radiance EXR compared here does not depend on it.

    body = Body(kind, mesh_path, radii, center, out_brdf, smooth)
    return Scene(path, name, seed, cam, sun, irradiance, body, spp, mb, np.asarray(com, float))
