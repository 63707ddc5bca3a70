import pickle
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import toy_body_arrays

from odoriko_core.body import BodyModel, BodyModelFileError, Shape
from odoriko_core.body.files import read_body_model_file


def test_shape_validation_names_the_field() -> None:
    assert Shape().betas == (0.0,) * 10
    assert Shape(gender="FEMALE", betas=np.arange(10)).gender == "female"
    for betas in (np.zeros(9), np.zeros(11), [0.0] * 9 + [float("nan")], [0.0] * 9 + [float("inf")], "tall"):
        with pytest.raises(ValueError, match="betas"):
            Shape(betas=betas)
    with pytest.raises(ValueError, match="gender"):
        Shape(gender="robot")
    with pytest.raises(ValueError, match="gender"):
        Shape(gender=None)  # type: ignore[arg-type]
    assert Shape(betas=[2.0] + [0.0] * 8 + [-1.0]).summary() == "neutral · β0 +2.0, β9 -1.0"


def test_real_files_load_through_body_model(toy_smpl_dir: Path) -> None:
    for gender in ("female", "male", "neutral"):
        body = BodyModel.load(gender, smpl_dir=toy_smpl_dir)
        assert body.gender == gender and body.num_vertices == 96 and body.body_model_id == "smpl"
        rest = body.rest_joints(np.zeros(10))
        assert torch.allclose(rest[0], body.joints(global_orient=np.zeros((1, 3)), body_pose=np.zeros((1, 21, 3)))[0])


def test_environment_variable_selects_the_smpl_folder(toy_smpl_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ODORIKO_SMPL_DIR", str(toy_smpl_dir))
    assert BodyModel.load("male").data.source == toy_smpl_dir / "SMPL_MALE.npz"


def test_forward_matches_fk_and_follows_shape(toy_smpl_dir: Path) -> None:
    body = BodyModel.load("male", smpl_dir=toy_smpl_dir)
    generator = torch.Generator().manual_seed(0)
    pose = 0.4 * torch.randn(5, 21, 3, generator=generator, dtype=torch.float64)
    root = torch.randn(5, 3, generator=generator, dtype=torch.float64)
    betas = torch.randn(5, 10, generator=generator, dtype=torch.float64)
    transl = torch.randn(5, 3, generator=generator, dtype=torch.float64)
    output = body.forward(global_orient=root, body_pose=pose, betas=betas, transl=transl)
    assert output.vertices.shape == (5, 96, 3) and output.joints.shape == (5, 24, 3)
    fk = body.joints(global_orient=root, body_pose=pose, betas=betas, transl=transl)
    assert torch.allclose(output.joints, fk, atol=1e-12)
    # The toy body's vertices are rigid with their joint, so skinned vertices regress onto the joints.
    assert torch.allclose(torch.einsum("jv,bvc->bjc", body._j_regressor, output.vertices), fk, atol=1e-12)
    assert not torch.allclose(body.rest_joints(betas[:1]), body.rest_joints(np.zeros(10)))


def test_pickle_with_chumpy_and_sparse_objects_loads_without_either(tmp_path: Path) -> None:
    """Imitate the official SMPL pickle: chumpy arrays and a scipy sparse regressor, read without chumpy."""
    arrays = toy_body_arrays(3)
    chumpy = types.ModuleType("chumpy")
    chumpy_ch = types.ModuleType("chumpy.ch")

    class Ch:  # pickles like chumpy.Ch: the value lives in the `x` entry of its state
        def __init__(self, value: np.ndarray) -> None:
            self.x = value

    Ch.__module__, Ch.__qualname__ = "chumpy.ch", "Ch"
    chumpy_ch.Ch = Ch
    sys.modules.update({"chumpy": chumpy, "chumpy.ch": chumpy_ch})
    try:
        import scipy.sparse

        content = {
            **arrays,
            "shapedirs": Ch(arrays["shapedirs"]),
            "J_regressor": scipy.sparse.csc_matrix(arrays["J_regressor"]),
        }
        path = tmp_path / "basicmodel_m_lbs_10_207_0_v1.1.0.pkl"
        path.write_bytes(pickle.dumps(content, protocol=2))
    finally:
        del sys.modules["chumpy"], sys.modules["chumpy.ch"]
    body = BodyModel.load("male", smpl_dir=tmp_path)
    assert np.allclose(body.data.shapedirs, arrays["shapedirs"])
    assert np.allclose(body.data.J_regressor, arrays["J_regressor"])


def test_pickle_that_runs_code_is_refused(tmp_path: Path) -> None:
    class Exploit:
        def __reduce__(self) -> tuple:
            return (print, ("pwned",))

    path = tmp_path / "SMPL_MALE.pkl"
    path.write_bytes(pickle.dumps({"v_template": Exploit()}))
    with pytest.raises(BodyModelFileError, match="refusing to load builtins.print"):
        BodyModel.load("male", smpl_dir=tmp_path)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"v_template": np.zeros((96, 2))}, "v_template"),
        ({"J_regressor": np.zeros((23, 96))}, "J_regressor"),
        ({"weights": np.full((96, 24), np.nan)}, "NaN"),
        ({"f": np.array([[0, 1, 500]])}, "faces"),
        ({"shapedirs": np.zeros((96, 3, 9))}, "shapedirs"),
    ],
)
def test_malformed_files_raise_clear_errors(tmp_path: Path, change: dict, message: str) -> None:
    path = tmp_path / "SMPL_FEMALE.npz"
    np.savez(path, **{**toy_body_arrays(), **change})
    with pytest.raises(BodyModelFileError, match=message):
        read_body_model_file(path, gender="female")


def test_missing_files_and_keys(tmp_path: Path) -> None:
    with pytest.raises(BodyModelFileError, match="SMPL folder not found"):
        BodyModel.load("male", smpl_dir=tmp_path / "nowhere")
    with pytest.raises(BodyModelFileError, match="no SMPL female model"):
        BodyModel.load("female", smpl_dir=tmp_path)
    arrays = toy_body_arrays()
    del arrays["weights"]
    np.savez(tmp_path / "SMPL_MALE.npz", **arrays)
    with pytest.raises(BodyModelFileError, match="missing weights"):
        BodyModel.load("male", smpl_dir=tmp_path)
    (tmp_path / "SMPL_NEUTRAL.npz").write_bytes(b"not a zip")
    with pytest.raises(BodyModelFileError, match="not a readable"):
        BodyModel.load("neutral", smpl_dir=tmp_path)


def test_bad_pose_inputs_raise_before_smplx(toy_smpl_dir: Path) -> None:
    body = BodyModel.load("neutral", smpl_dir=toy_smpl_dir)
    good = {"global_orient": np.zeros((2, 3)), "body_pose": np.zeros((2, 21, 3))}
    with pytest.raises(ValueError, match="body_pose must hold 21 or 23 joints"):
        body.forward(global_orient=np.zeros((2, 3)), body_pose=np.zeros((2, 20, 3)))
    with pytest.raises(ValueError, match="body_pose has batch 3"):
        body.forward(global_orient=np.zeros((2, 3)), body_pose=np.zeros((3, 21, 3)))
    with pytest.raises(ValueError, match="NaN"):
        body.forward(global_orient=np.full((2, 3), np.nan), body_pose=np.zeros((2, 21, 3)))
    with pytest.raises(ValueError, match="betas must be"):
        body.forward(**good, betas=np.zeros((2, 9)))
    with pytest.raises(ValueError, match="transl"):
        body.forward(**good, transl=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="gender"):
        BodyModel.load("robot", smpl_dir=toy_smpl_dir)


def test_bundled_body_loads_through_the_same_path(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("ODORIKO_SMPL_DIR", raising=False)
    heights = {}
    for gender in ("female", "male", "neutral"):
        body = BodyModel.load(gender)
        assert body.data.source.name == f"SMPL_{gender.upper()}.npz"
        assert body.body_model_id == "odoriko-procedural-v1" and body.num_vertices >= 3000
        assert set(body.landmark_vertex_ids) >= {"nose", "leye", "reye", "lear", "rear", "LHeel", "RBigToe"}
        vertices = body.shaped_vertices(np.zeros(10))[0]
        heights[gender] = float(vertices[:, 1].max() - vertices[:, 1].min())
    assert heights["female"] < heights["neutral"] < heights["male"]


def test_the_lowest_height_is_the_full_meshs_within_a_millimetre() -> None:
    """`lowest_height` ranks frames on the support vertices and takes every vertex's height only at the
    lowest; on corpus motion, a clip that turns and tumbles, a single frame and a shape that changes
    every frame, it is the full mesh's answer."""
    from conftest import smooth_turning_clip

    from odoriko_core.body import Shape
    from odoriko_core.data.corpus import generate_clip
    from odoriko_core.motion import clip_vertices

    body = BodyModel.load("male")
    rng = np.random.default_rng(1)
    tumbling = smooth_turning_clip(frames=120, seed=4)
    tumbling = tumbling.__class__(
        global_orient=rng.normal(size=(120, 3)) * 1.5,
        body_pose=tumbling.body_pose,
        transl=tumbling.transl,
        shape=tumbling.shape,
    )
    clips = [generate_clip(index, seed=0).clip for index in (0, 5, 11)] + [tumbling, tumbling.slice(7, 8)]
    assert len(body.support_vertex_ids) < body.num_vertices / 5
    for clip in clips:
        clip = clip.with_shape(Shape("male", rng.uniform(-3, 3, 10)))
        full = float(clip_vertices(clip, body)[..., 2].min())
        fast = body.lowest_height(
            global_orient=clip.global_orient,
            body_pose=clip.body_pose,
            betas=np.tile(clip.shape.betas_array(), (clip.num_frames, 1)),
            transl=clip.transl,
        )
        assert abs(fast - full) < 1e-3, (clip.num_frames, fast, full)
    # a shape that changes from frame to frame takes the per-frame path
    clip = clips[1]
    betas = np.linspace(-2.5, 2.5, clip.num_frames)[:, None] * rng.uniform(-1, 1, 10)
    full = float(
        body.forward(global_orient=clip.global_orient, body_pose=clip.body_pose, betas=betas, transl=clip.transl)
        .vertices[..., 2]
        .min()
    )
    fast = body.lowest_height(
        global_orient=clip.global_orient, body_pose=clip.body_pose, betas=betas, transl=clip.transl
    )
    assert abs(fast - full) < 1e-3, (fast, full)


def test_vertex_heights_of_a_long_clip_are_posed_in_pieces_with_the_same_result(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A long clip is posed `HEIGHT_CHUNK` frames at a time (memory flat in its length); the pieces give
    the heights that posing it at once gives, per-frame βs included."""
    import odoriko_core.body.model as model_module

    body = BodyModel.load("female")
    rng = np.random.default_rng(3)
    frames = 23
    arguments = {
        "global_orient": rng.normal(size=(frames, 1, 3)) * 0.3,
        "body_pose": rng.normal(size=(frames, 21, 3)) * 0.3,
        "transl": rng.normal(size=(frames, 3)),
        "vertex_ids": body.support_vertex_ids,
    }
    for betas in (rng.normal(size=(1, 10)), rng.normal(size=(frames, 10))):
        whole = body.vertex_heights(**arguments, betas=betas)
        monkeypatch.setattr(model_module, "HEIGHT_CHUNK", 5)
        pieces = body.vertex_heights(**arguments, betas=betas)
        monkeypatch.undo()
        assert pieces.shape == (frames, len(body.support_vertex_ids))
        torch.testing.assert_close(pieces, whole, rtol=0, atol=1e-6)
