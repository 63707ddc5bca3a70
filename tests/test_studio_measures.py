"""The Measures table reads each body's motion with the evaluation module's measures."""

from __future__ import annotations

import io

import numpy as np
import pytest

from odoriko_core.body import BodyModel
from odoriko_core.data.corpus import generate_clip
from odoriko_core.motion import clip_joints
from odoriko_core.motion.biomechanics import gait_parameters
from odoriko_core.motion.cleanup import clean_contacts
from studio.panels.measures import measure, measures_csv, measures_table


def _walk_and_still() -> tuple:
    walk = next(sample for i in range(200) if (sample := generate_clip(i, seed=0)).families == ("walk",))
    still = walk.clip.slice(0, 1)
    still = still.__class__(
        global_orient=np.repeat(still.global_orient, 60, 0),
        body_pose=np.repeat(still.body_pose, 60, 0),
        transl=np.repeat(still.transl, 60, 0),
        shape=still.shape,
    )
    return walk.clip, still


def test_a_walk_has_a_gait_and_a_still_body_has_none() -> None:
    walk, still = _walk_and_still()
    body = BodyModel.load(walk.shape.gender)
    walking, standing = measure(walk, body), measure(still, body, music_beats=[10, 20, 30])
    expected = gait_parameters(clip_joints(walk, body).numpy()[:, :22], fps=walk.fps)
    assert walking.stride_m == expected.stride_length and walking.cadence_spm == expected.cadence
    assert 1.3 < walking.height_m < 2.1 and walking.beat_hits is None
    assert standing.stride_m is None and standing.jump_m == 0.0 and standing.beat_hits == 0.0
    table = measures_table([("<b>1</b> · female", walking), ("2 · male", standing)])
    gait, hips_and_feet = (part.splitlines() for part in table.split("\n\n"))
    assert len(gait) == len(hips_and_feet) == 4 and "beat hits" in gait[0] and "<b>" not in table
    assert f"| &ensp;{expected.stride_length:.2f} |" in gait[2] and "| &ensp;– |" in gait[3]
    assert gait[1] == "|---" + "|---:" * 6 + "|"  # figures right-aligned
    assert "HEA cm" in hips_and_feet[0] and f"{100 * walking.hip_ellipse_m:.1f}" in hips_and_feet[2]


def test_the_table_says_how_the_feet_meet_the_floor() -> None:
    walk, still = _walk_and_still()
    body = BodyModel.load(walk.shape.gender)
    lifted = walk.__class__(walk.global_orient, walk.body_pose, walk.transl + [0.0, 0.0, 0.04], walk.shape)
    walking, floating, standing = measure(walk, body), measure(lifted, body), measure(still, body)
    assert floating.float_cm == pytest.approx(walking.float_cm + 4.0, abs=0.01)
    assert abs(measure(clean_contacts(lifted, body), body).float_cm) < 0.5
    assert 0.0 <= walking.skate < 0.2 and standing.skate == 0.0
    header = measures_table([("1", walking)]).split("\n\n")[1].splitlines()[0]
    assert "float cm" in header and "skate %" in header


def test_the_measures_leave_the_studio_as_csv() -> None:
    """Every figure of every body, in a file a spreadsheet reads; a measure that does not apply is empty,
    and a title holding a comma stays one cell."""
    import csv
    import io

    walk, still = _walk_and_still()
    body = BodyModel.load(walk.shape.gender)
    walking, standing = measure(walk, body), measure(still, body)
    names = ("size", "girth")
    data = measures_csv([("1 · female, β0 +1.0", walk.shape, walking), ("2", still.shape, standing)], beta_names=names)
    rows = list(csv.reader(io.StringIO(data.decode())))
    assert rows[0][:7] == ["body", "gender", "beta0_size", "beta1_girth", "height_m", "stride_m", "cadence_spm"]
    assert len(rows) == 3 and rows[1][:2] == ["1 · female, β0 +1.0", walk.shape.gender]
    assert float(rows[1][2]) == pytest.approx(walk.shape.betas[0], rel=1e-5)  # a sweep's β beside its measures
    stride = rows[0].index("stride_m")
    assert float(rows[1][stride]) == pytest.approx(walking.stride_m, rel=1e-5)
    assert rows[2][stride] == "" and rows[2][rows[0].index("beat_hits")] == ""


def test_the_sweep_plot_leaves_the_studio_as_a_png() -> None:
    from PIL import Image

    from studio.panels.plot_image import plot_png

    data = plot_png([-2.0, 0.0, 2.0], [1.5, 1.7, 1.9], x_label="β0 size", y_label="height (m)", title="a walk")
    image = Image.open(io.BytesIO(data))
    assert image.format == "PNG" and image.size == (960, 600)
    pixels = np.asarray(image.convert("RGB"))
    line = np.all(np.abs(pixels.astype(int) - (0x2A, 0x6F, 0x97)) < 30, axis=-1)
    assert line.sum() > 500  # the line and its points are drawn
