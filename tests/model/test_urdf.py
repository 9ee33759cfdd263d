"""URDF: regenerating is a no-op; bad URDFs are refused naming what is wrong."""

import filecmp
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from insectdyn.errors import ParameterError
from insectdyn.model import load_model, write_urdf
from insectdyn.model.urdf import REPO_URDF, SIDES, WING_JOINTS, urdf_text


def test_regenerating_urdf_changes_nothing(tmp_path):
    path = write_urdf(directory=tmp_path)
    assert path.read_text() == REPO_URDF.read_text()
    for mesh in (REPO_URDF.parent / "meshes").iterdir():
        assert filecmp.cmp(mesh, tmp_path / "meshes" / mesh.name, shallow=False), mesh.name


def test_model_matches_parameters(hawkmoth):
    s = hawkmoth.summary()
    p = hawkmoth.params
    assert s["total_mass_kg"] == pytest.approx(p.total_mass, rel=1e-9)
    assert s["wing_flapping_inertia_kg_m2"] == pytest.approx(1.84e-8, rel=0.015)
    # centre of mass behind and below the hinges (reference: 0.1-0.2 body lengths behind)
    assert 0.1 <= s["com_behind_hinge_over_L"] <= 0.2
    assert s["com_below_hinge_m"] > 0
    assert 1.4e-7 <= s["body_pitch_inertia_kg_m2"] <= 3.4e-7


def test_joint_indices_found_by_name(hawkmoth):
    m = hawkmoth.pin_model
    for side in SIDES:
        for j in WING_JOINTS:
            jid = m.getJointId(f"{side}_{j}")
            assert hawkmoth.wing_q_index[(side, j)] == m.joints[jid].idx_q


def test_left_right_mirror_symmetry(hawkmoth):
    """Equal joint angles on both sides give mirror-image wing poses (y -> -y)."""
    m = hawkmoth.pin_model
    d = m.createData()
    q = pin.neutral(m)
    rng = np.random.default_rng(1)
    for j in WING_JOINTS:
        angle = rng.uniform(-1, 1)
        for side in SIDES:
            q[hawkmoth.wing_q_index[(side, j)]] = angle
    pin.forwardKinematics(m, d, q)
    mirror = np.diag([1.0, -1.0, 1.0])
    L = d.oMi[hawkmoth.wing_joint_id[("left", "rotation")]]
    R = d.oMi[hawkmoth.wing_joint_id[("right", "rotation")]]
    assert np.allclose(mirror @ L.translation, R.translation, atol=1e-15)
    assert np.allclose(mirror @ L.rotation @ mirror, R.rotation, atol=1e-14)


def _without_joint(tmp_path: Path, joint: str) -> Path:
    path = write_urdf(directory=tmp_path)
    path.write_text(urdf_text(load_model().params).replace(f'name="{joint}"', 'name="renamed"'))
    return path


def test_urdf_missing_wing_joint(tmp_path):
    with pytest.raises(ParameterError, match="left_deviation"):
        load_model(_without_joint(tmp_path, "left_deviation"))


def test_urdf_non_positive_definite_inertia(tmp_path):
    text = write_urdf(directory=tmp_path).read_text()
    start = text.index('<inertia ixx="')
    end = text.index('"', start + len('<inertia ixx="'))
    bad = text[: start + len('<inertia ixx="')] + "-1e-6" + text[end:]
    p = tmp_path / "bad.urdf"
    p.write_text(bad)
    with pytest.raises(ParameterError, match="body|inertia"):
        load_model(p)


def test_urdf_not_found_and_unreadable(tmp_path):
    with pytest.raises(ParameterError, match="not found"):
        load_model(tmp_path / "none.urdf")
    p = tmp_path / "x.urdf"
    p.write_text("<robot")
    with pytest.raises(ParameterError, match="cannot be read.*XML_ERROR_PARSING_ELEMENT"):
        load_model(p)  # urdfdom's reason (printed by the C++ parser) is in the message


def test_cli_bad_urdf_is_one_line_with_the_parsers_reason(tmp_path, capfd):
    """urdfdom writes its parse error to file descriptor 2 itself before pinocchio raises: the
    CLI's error is still one line (the parser's reason in it), nothing else on stderr."""
    from insectdyn.cli import main

    p = tmp_path / "x.urdf"
    p.write_text("<robot")
    assert main(["info", "--urdf", str(p)]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot be read" in err[0] and "Line number=1" in err[0]
    assert main(["info"]) == 0  # the good default after it: stderr restored, nothing on it
    assert capfd.readouterr().err == ""


def test_cli_output_into_a_closed_pipe_stops_quietly(tmp_path):
    """``insectdyn info | head -1``: the reader goes away; the CLI stops with 141 (SIGPIPE),
    no traceback."""
    import subprocess
    import sys

    code = "import sys; from insectdyn.cli import main; sys.exit(main(['info']))"
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()  # nobody reads: the first write (flush) meets a broken pipe
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141 and "Traceback" not in err, err
