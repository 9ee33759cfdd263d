"""URDF generation from a parameter file, and loading of an insect URDF into Pinocchio.

The tree (docs/conventions.md): a free-floating ``body`` link and, per wing side
(``left``, ``right``), four revolute joints in series at the hinge:

- ``<side>_stroke_plane`` about +y_b: the stroke plane's inclination to the body, β + χ. It
  changes with flight speed, so it is a prescribed joint held constant over a wingbeat rather
  than a constant of the URDF;
- ``<side>_sweep`` φ about the stroke-plane normal (positive forward, toward the head);
- ``<side>_deviation`` θ about the swept chord line (positive up, out of the stroke plane);
- ``<side>_rotation`` α about the span (positive leading edge up; α = 0 is the chord in the stroke
  plane with the leading edge forward, so α ≈ 90° is the mean of a symmetric hovering stroke).

The right side's axes are the mirror images of the left's, so equal angles on both sides are a
symmetric motion.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np
import pinocchio as pin

from insectdyn.errors import ParameterError
from insectdyn.model.geometry import BodyShape, MassProperties, WingPlanform
from insectdyn.model.parameters import InsectParameters, load_parameters

SIDES = ("left", "right")
WING_JOINTS = ("stroke_plane", "sweep", "deviation", "rotation")
# Joint axes in the parent frame at zero angle, per side (right = mirror image of left).
JOINT_AXES = {
    "left": {"stroke_plane": (0, 1, 0), "sweep": (0, 0, -1), "deviation": (1, 0, 0),
             "rotation": (0, -1, 0)},
    "right": {"stroke_plane": (0, 1, 0), "sweep": (0, 0, 1), "deviation": (-1, 0, 0),
              "rotation": (0, -1, 0)},
}
_LIMIT = 2 * np.pi  # revolute (not continuous: Pinocchio would use cos/sin coordinates)
REPO_URDF = Path(__file__).resolve().parents[2] / "urdf" / "hawkmoth.urdf"
_MESH_SEGMENTS = 24


def joint_name(side: str, joint: str) -> str:
    return f"{side}_{joint}"


def _f(x: float) -> str:
    return f"{float(x):.9g}"


def _vec(v) -> str:
    return " ".join(_f(x) for x in v)


# ---------------------------------------------------------------------------- meshes (STL)


def _stl(name: str, triangles: np.ndarray) -> str:
    lines = [f"solid {name}"]
    for tri in triangles:
        n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
        norm = np.linalg.norm(n)
        n = n / norm if norm > 0 else n
        lines.append(f"  facet normal {_vec(n)}")
        lines.append("    outer loop")
        lines.extend(f"      vertex {_vec(p)}" for p in tri)
        lines.append("    endloop")
        lines.append("  endfacet")
    lines.append(f"endsolid {name}")
    return "\n".join(lines) + "\n"


def body_triangles(shape: BodyShape, x_com_from_nose: float) -> np.ndarray:
    """Surface of revolution in the body frame (x toward the nose, origin at the body's CoM)."""
    s = np.linspace(0.0, shape.length, 41)
    r = shape.radius(s)
    x = x_com_from_nose - s
    th = np.linspace(0, 2 * np.pi, _MESH_SEGMENTS + 1)
    ring = np.stack([np.zeros_like(th), np.cos(th), np.sin(th)], axis=-1)
    pts = x[:, None, None] * np.array([1.0, 0, 0]) + r[:, None, None] * ring[None]
    tris = []
    for i in range(len(s) - 1):
        for j in range(_MESH_SEGMENTS):
            a, b, c, d = pts[i, j], pts[i, j + 1], pts[i + 1, j + 1], pts[i + 1, j]
            tris.append((a, c, b))
            tris.append((a, d, c))
    return np.array(tris)


def wing_triangles(planform: WingPlanform, thickness: float, side: str) -> np.ndarray:
    """Thin slab of the planform in the wing link frame (mirrored in y for the right wing)."""
    sign = 1.0 if side == "left" else -1.0
    le = np.stack([planform.x_le, sign * planform.y, np.zeros_like(planform.y)], axis=-1)
    te = np.stack([planform.x_te, sign * planform.y, np.zeros_like(planform.y)], axis=-1)
    h = np.array([0.0, 0.0, thickness / 2])
    tris = []
    for i in range(len(planform.y) - 1):
        quad = (le[i], le[i + 1], te[i + 1], te[i])
        for dz, flip in ((h, False), (-h, True)):
            a, b, c, d = (p + dz for p in quad)
            t1, t2 = ((a, b, c), (a, c, d)) if not flip else ((a, c, b), (a, d, c))
            tris.extend([t1, t2])
    if side == "right":  # mirroring reverses orientation; restore outward normals
        tris = [(t[0], t[2], t[1]) for t in tris]
    return np.array(tris)


# ---------------------------------------------------------------------------- URDF text


def _inertial(mp: MassProperties) -> str:
    I = mp.inertia
    return (
        "    <inertial>\n"
        f'      <origin xyz="{_vec(mp.com)}" rpy="0 0 0"/>\n'
        f'      <mass value="{_f(mp.mass)}"/>\n'
        f'      <inertia ixx="{_f(I[0, 0])}" ixy="{_f(I[0, 1])}" ixz="{_f(I[0, 2])}" '
        f'iyy="{_f(I[1, 1])}" iyz="{_f(I[1, 2])}" izz="{_f(I[2, 2])}"/>\n'
        "    </inertial>\n"
    )


def _visual(mesh: str, rgba: str) -> str:
    geom = f'<geometry><mesh filename="{mesh}"/></geometry>'
    return (
        f'    <visual>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n      {geom}\n'
        f'      <material name="{Path(mesh).stem}"><color rgba="{rgba}"/></material>\n'
        f"    </visual>\n"
        f'    <collision>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n      {geom}\n'
        f"    </collision>\n"
    )


def _joint(name: str, parent: str, child: str, xyz, axis) -> str:
    return (
        f'  <joint name="{name}" type="revolute">\n'
        f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
        f'    <origin xyz="{_vec(xyz)}" rpy="0 0 0"/>\n    <axis xyz="{_vec(axis)}"/>\n'
        f'    <limit lower="{_f(-_LIMIT)}" upper="{_f(_LIMIT)}" effort="1" velocity="1000"/>\n'
        "  </joint>\n"
    )


@dataclass(frozen=True)
class DerivedGeometry:
    """Geometry and mass properties derived from a parameter set (body frame, SI)."""

    planform: WingPlanform
    body_shape: BodyShape
    body_mass: MassProperties  # in the body frame (origin at the body's own CoM)
    wing_mass: MassProperties  # in the left wing's link frame
    x_com_from_nose: float
    hinge_left_b: np.ndarray

    @classmethod
    def from_parameters(cls, params: InsectParameters) -> DerivedGeometry:
        planform = WingPlanform.from_parameters(params.wing)
        shape = BodyShape.from_parameters(params.body)
        nose = shape.mass_properties(params.body.mass)
        x_c = float(nose.com[0])
        body_mp = MassProperties(params.body.mass, np.zeros(3), nose.inertia)
        L = params.body.length
        hinge = np.array([
            x_c - params.body.hinge_x_from_nose_over_L * L,
            params.body.hinge_y_over_L * L,
            params.body.hinge_z_over_L * L,
        ])
        wing_mp = planform.mass_properties(params.wing.mass, params.wing.mass_density_exponent)
        return cls(planform, shape, body_mp, wing_mp, x_c, hinge)


def urdf_text(params: InsectParameters, mesh_prefix: str = "meshes/") -> str:
    """The URDF document of ``params`` (see the module docstring for the tree)."""
    geo = DerivedGeometry.from_parameters(params)
    out = [
        '<?xml version="1.0"?>\n',
        f"<!-- Generated by insectdyn.model.write_urdf from {escape(Path(params.path).name)}"
        " - do not edit by hand. -->\n",
        f'<robot name="{escape(params.name.split(" ")[0].replace(" ", "_"))}">\n',
        '  <link name="body">\n',
        _inertial(geo.body_mass),
        _visual(f"{mesh_prefix}body.stl", "0.55 0.42 0.30 1"),
        "  </link>\n",
    ]
    for side in SIDES:
        sign = 1.0 if side == "left" else -1.0
        hinge = geo.hinge_left_b * np.array([1.0, sign, 1.0])
        parent = "body"
        for k, j in enumerate(WING_JOINTS):
            child = f"{side}_wing" if j == "rotation" else f"{side}_{j}_link"
            xyz = hinge if k == 0 else np.zeros(3)
            out.append(_joint(joint_name(side, j), parent, child, xyz, JOINT_AXES[side][j]))
            out.append(f'  <link name="{child}">\n')
            if j == "rotation":
                wm = geo.wing_mass
                mirror = np.diag([1.0, sign, 1.0])
                mp = MassProperties(wm.mass, mirror @ wm.com, mirror @ wm.inertia @ mirror)
                out.append(_inertial(mp))
                out.append(_visual(f"{mesh_prefix}wing_{side}.stl", "0.85 0.75 0.45 0.9"))
            out.append("  </link>\n")
            parent = child
    out.append("</robot>\n")
    return "".join(out)


def write_urdf(params: InsectParameters | None = None, directory: str | Path | None = None) -> Path:
    """Write ``hawkmoth.urdf``-style files (URDF and STL meshes) for ``params``.

    Deterministic: regenerating from the same parameter file writes identical bytes, which the
    test suite uses to prove that the committed ``urdf/`` is current.
    """
    params = params or load_parameters()
    directory = Path(directory) if directory is not None else REPO_URDF.parent
    (directory / "meshes").mkdir(parents=True, exist_ok=True)
    geo = DerivedGeometry.from_parameters(params)
    meshes = {"body.stl": body_triangles(geo.body_shape, geo.x_com_from_nose)}
    for side in SIDES:
        meshes[f"wing_{side}.stl"] = wing_triangles(geo.planform, params.wing.thickness, side)
    for name, tris in meshes.items():
        (directory / "meshes" / name).write_text(_stl(Path(name).stem, tris))
    path = directory / "hawkmoth.urdf"
    path.write_text(urdf_text(params))
    return path


# ---------------------------------------------------------------------------- loading


@dataclass(frozen=True)
class InsectModel:
    """Immutable insect model: parameters, Pinocchio model and geometry models.

    ``pin_model`` has a free-flyer root (q = p, quat xyzw, joint angles; v body-local) and the
    eight wing joints; ``wing_q_index``/``wing_v_index`` map ``(side, joint)`` to indices, found
    by name (joint order follows the tree and must not be assumed).
    """

    params: InsectParameters
    geometry: DerivedGeometry
    pin_model: pin.Model
    visual_model: pin.GeometryModel
    collision_model: pin.GeometryModel
    urdf_path: Path
    wing_q_index: dict[tuple[str, str], int] = field(default_factory=dict)
    wing_v_index: dict[tuple[str, str], int] = field(default_factory=dict)
    wing_joint_id: dict[tuple[str, str], int] = field(default_factory=dict)

    @property
    def mass(self) -> float:
        return float(sum(inertia.mass for inertia in self.pin_model.inertias))

    def hinge_b(self, side: str) -> np.ndarray:
        """Hinge position of a wing in the body frame (from the URDF)."""
        jid = self.wing_joint_id[(side, "stroke_plane")]
        return np.array(self.pin_model.jointPlacements[jid].translation)

    def summary(self) -> dict[str, float | str]:
        """Headline numbers of the model (SI), for the CLI and the docs."""
        g = self.geometry
        body = self.pin_model.inertias[1]
        wing = self.pin_model.inertias[self.wing_joint_id[("left", "rotation")]]
        hinge = self.hinge_b("left")
        return {
            "name": self.params.name,
            "urdf": str(self.urdf_path),
            "total_mass_kg": self.mass,
            "body_mass_kg": float(body.mass),
            "wing_mass_kg": float(wing.mass),
            "wing_length_m": self.params.wing.length,
            "wing_area_m2": g.planform.area,
            "wing_r2_over_R": g.planform.r2 / self.params.wing.length,
            "wing_flapping_inertia_kg_m2": float(
                wing.inertia[2, 2] + wing.mass * (wing.lever[0] ** 2 + wing.lever[1] ** 2)
            ),
            "body_pitch_inertia_kg_m2": float(body.inertia[1, 1]),
            "body_length_m": g.body_shape.length,
            "com_behind_hinge_over_L": float(hinge[0] / g.body_shape.length),
            "com_below_hinge_m": float(hinge[2]),
        }


def _check_joints(model: pin.Model, path: Path) -> None:
    for side in SIDES:
        for j in WING_JOINTS:
            name = joint_name(side, j)
            if not model.existJointName(name):
                required = ", ".join(joint_name(s, w) for s in SIDES for w in WING_JOINTS)
                raise ParameterError(f"{path}: joint '{name}' missing (required wing joints: "
                                     f"{required})")
            jm = model.joints[model.getJointId(name)]
            if jm.nq != 1 or jm.nv != 1:
                raise ParameterError(f"{path}: joint '{name}' must be revolute (1 dof), "
                                     f"got {jm.shortname()}")


def _check_inertia(path: Path, joint: str, inertia: pin.Inertia) -> None:
    """Mass >= 0, inertia finite, positive semi-definite and obeying the triangle inequality."""
    where = f"URDF {path}: link moved by joint '{joint}'"
    if not np.all(np.isfinite(inertia.toDynamicParameters())):
        raise ParameterError(f"{where}: mass or inertia is not finite")
    if inertia.mass < 0:
        raise ParameterError(f"{where}: mass {inertia.mass:g} kg out of allowed range [0, inf)")
    eig = np.linalg.eigvalsh(inertia.inertia)
    tol = 1e-12 * max(1.0, float(np.max(np.abs(eig))))
    if eig[0] < -tol or eig[2] > eig[0] + eig[1] + tol:
        raise ParameterError(f"{where}: inertia tensor not physical (principal moments "
                             f"{eig.tolist()} must be >= 0 and obey I1 + I2 >= I3)")


def load_model(path: str | Path | None = None,
               parameters: InsectParameters | str | Path | None = None) -> InsectModel:
    """Load an insect URDF (default: the hawkmoth) with a free-flyer root.

    Any URDF with the eight wing joint names works; its masses, inertias and hinges define the
    dynamics. ``parameters`` (default: the packaged hawkmoth file) supplies the aerodynamic
    shapes (wing planform, body profile) and the environment.
    """
    if not isinstance(parameters, InsectParameters):
        parameters = load_parameters(parameters)
    if path is None:
        path = REPO_URDF if REPO_URDF.is_file() else _cached_default(parameters)
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"URDF {path}: not found")
    with _native_stderr() as said:
        try:
            model, collision, visual = pin.buildModelsFromUrdf(
                str(path), str(path.parent), pin.JointModelFreeFlyer()
            )
        except (RuntimeError, ValueError) as exc:
            model, why = None, str(exc).splitlines()[0]
    if model is None:
        parser = said[0].strip().splitlines()
        if parser:  # urdfdom's own reason (its first line), e.g. the XML error
            why = f"{why}; {' '.join(parser[0].split())}"
        raise ParameterError(f"URDF {path}: cannot be read ({why})") from None
    if said[0]:
        sys.stderr.write(said[0])  # a warning of the parser on a model that loads
    _check_joints(model, path)
    for i, inertia in enumerate(model.inertias[1:], start=1):
        _check_inertia(path, model.names[i], inertia)
    keys = [(s, j) for s in SIDES for j in WING_JOINTS]
    ids = {k: model.getJointId(joint_name(*k)) for k in keys}
    return InsectModel(
        params=parameters,
        geometry=DerivedGeometry.from_parameters(parameters),
        pin_model=model,
        visual_model=visual,
        collision_model=collision,
        urdf_path=path,
        wing_q_index={k: model.joints[i].idx_q for k, i in ids.items()},
        wing_v_index={k: model.joints[i].idx_v for k, i in ids.items()},
        wing_joint_id=ids,
    )


@contextlib.contextmanager
def _native_stderr():
    """Capture what native code writes to file descriptor 2 (urdfdom prints its parse errors
    there, before pinocchio raises): yields a one-item list holding the text afterwards, so
    that a bad URDF is one line of ours, not the C++ library's lines too."""
    said = [""]
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        sys.stderr.flush()
        saved = os.dup(2)
        os.dup2(tmp.fileno(), 2)
        try:
            yield said
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            said[0] = tmp.read().decode(errors="replace")


def _cached_default(params: InsectParameters) -> Path:
    """Generate the default URDF once into a cache folder (installed, non-editable package)."""
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "insectdyn" / "urdf"
    path = base / "hawkmoth.urdf"
    if not path.is_file() or path.read_text() != urdf_text(params):
        write_urdf(params, base)
    return path
