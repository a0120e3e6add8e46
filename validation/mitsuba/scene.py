"""Read a shapecube scene as `render-scene --resolved` resolves it.

The renderer is the one reader of scene files: `render-scene --resolved SCENE.toml` checks the
scene, fills in its defaults and prints it resolved as JSON (camera frame, world Sun direction,
absolute mesh path, centre of mass). This module turns that JSON into the quantities both
renderers must agree on, so the translator keeps no key lists, defaults or Sun-from-phase
maths of its own. It does not import Mitsuba, so the driver scripts can use it without the
virtual environment.

The `render-scene` binary is `$SHAPECUBE_RENDER_SCENE` if set, else `target/release/render-scene`
of the checkout; `load_scene(path, render_scene=...)` overrides both. Scenes that Mitsuba cannot
reproduce here (a built-in analog body, an extended Sun) raise ``SceneError`` naming the file.
"""

from __future__ import annotations

import json
import os
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]


class SceneError(Exception):
    """A scene file that cannot be read, is not a valid shapecube scene, or has no Mitsuba form."""


@dataclass
class Camera:
    """Pinhole camera of docs/conventions.md §1 (OpenCV axes: x right, y down, z forward)."""

    width: int
    height: int
    fov_deg: float
    f_px: float
    position: np.ndarray
    look_at: np.ndarray
    up: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray

    def project(self, p: np.ndarray) -> tuple[float, float]:
        """Continuous image coordinates (u, v) of a world point (docs/conventions.md §1)."""
        d = p - self.position
        X, Y, Z = float(d @ self.x), float(d @ self.y), float(d @ self.z)
        return (self.width / 2.0 + self.f_px * X / Z, self.height / 2.0 + self.f_px * Y / Z)


@dataclass
class Body:
    """The body: a mesh file, a sphere or an axis-aligned ellipsoid."""

    kind: str  # "mesh" | "sphere" | "ellipsoid"
    mesh_path: Path | None
    radii: np.ndarray | None  # sphere: [r, r, r]
    center: np.ndarray | None
    brdf: dict  # as the renderer resolved it: "model" and every parameter, defaults included
    smooth_normals: bool


@dataclass
class Scene:
    """A resolved scene with everything both renderers must agree on."""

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
    resolved: dict  # the whole of `render-scene --resolved`'s JSON


def render_scene_bin() -> Path:
    """The `render-scene` used to resolve scenes."""
    env = os.environ.get("SHAPECUBE_RENDER_SCENE")
    return Path(env) if env else REPO / "target" / "release" / "render-scene"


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


def resolve(path: Path, render_scene: Path | None = None) -> dict:
    """`render-scene --resolved PATH` as a dict; its error message if the scene is rejected."""
    exe = render_scene or render_scene_bin()
    if not exe.is_file():
        raise SceneError(f"{exe} not found (build it: cargo build --release -p renderer)")
    p = subprocess.run([str(exe), "--resolved", str(path)], capture_output=True, text=True)
    if p.returncode != 0:
        msg = " ".join(line.removeprefix("error: ") for line in p.stderr.splitlines() if line.startswith("error:"))
        raise SceneError(msg or p.stderr.strip() or f"render-scene exited {p.returncode}")
    try:
        return json.loads(p.stdout)
    except json.JSONDecodeError as e:
        raise SceneError(f"render-scene --resolved printed no JSON: {e}") from e


def _vec(v) -> np.ndarray:
    return np.asarray(v, dtype=np.float64)


def from_resolved(path: Path, r: dict) -> Scene:
    """The scene of one `render-scene --resolved` document."""
    c = r["camera"]
    cam = Camera(
        width=int(c["resolution"][0]),
        height=int(c["resolution"][1]),
        fov_deg=float(c["fov_deg"]),
        f_px=float(c["f_px"]),
        position=_vec(c["position"]),
        look_at=_vec(c["look_at"]),
        up=_vec(c["up"]),
        x=_vec(c["x"]),
        y=_vec(c["y"]),
        z=_vec(c["z"]),
    )
    s = r["sun"]
    if float(s["angular_radius_deg"]) != 0.0:
        raise SceneError("sun.angular_radius_deg > 0 (extended Sun) has no Mitsuba counterpart here")
    b = r["body"]
    kind = b["kind"]
    if kind == "analog":
        raise SceneError(f"body.analog = {b['analog']!r}: a built-in analog has no mesh file for Mitsuba")
    if kind not in ("mesh", "sphere", "ellipsoid"):
        raise SceneError(f"unknown body kind {kind!r} in render-scene's output")
    body = Body(
        kind=kind,
        mesh_path=Path(b["mesh"]) if b["mesh"] is not None else None,
        radii=_vec(b["radii"]) if b["radii"] is not None else None,
        center=_vec(b["center"]) if b["center"] is not None else None,
        brdf=dict(b["brdf"]),
        smooth_normals=bool(b["smooth_normals"]),
    )
    return Scene(
        path=path,
        name=r["name"],
        seed=int(r["seed"]),
        camera=cam,
        sun_direction=_vec(s["direction"]),
        irradiance=float(s["irradiance"]),
        body=body,
        spp=int(r["render"]["spp"]),
        max_bounces=int(r["render"]["max_bounces"]),
        com_world=_vec(b["com_world"]),
        resolved=r,
    )


def load_scene(path: str | Path, render_scene: Path | None = None) -> Scene:
    """Resolve a scene file with `render-scene --resolved`; errors name the file."""
    path = Path(path)
    try:
        return from_resolved(path, resolve(path, render_scene))
    except SceneError as e:
        msg = str(e)
        raise SceneError(msg if str(path) in msg else f"{path}: {msg}") from None
