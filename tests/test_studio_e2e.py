"""The studio end to end: a real headless chromium against a studio started in-process on a free port.

Each step is checked twice: on the server (the session's state: clips, shapes, bodies) and in the
browser (screenshots of the 3D view that must change). The screenshots are kept in docs/images.
Without chromium or Playwright the browser tests skip, unless ODORIKO_REQUIRE_BROWSER=1 (CI), where
they fail instead.
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import re
import shutil
import socket
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from odoriko_core.body import BodyModel, Shape
from odoriko_core.export import load_npz
from odoriko_core.motion import MotionClip, clip_joints
from odoriko_core.pipeline import Odoriko
from studio.session import Session
from studio.stage.scene import bone_track

CHROMIUM = Path(os.environ.get("ODORIKO_CHROMIUM", "/usr/bin/chromium"))
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-quic", "--no-first-run", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--use-gl=angle", "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]  # fmt: skip
IMAGES = Path(__file__).resolve().parents[1] / "docs" / "images"
VIEWPORT = {"width": 1280, "height": 800}
SCENE_CLIP = {"x": 0, "y": 0, "width": 870, "height": 800}  # the 3D view left of the control panel
TIMEOUT_S = 90.0
SHOW_WAIT_S = 40.0
SEEK_WAIT_S = 30.0  # a typed frame reaches the clock in seconds under load; longer is a lost update


# ---------------------------------------------------------------------------------------- no browser
def test_bone_poses_match_forward_kinematics() -> None:
    """The bone positions the browser skins with are the body model's own posed joints."""
    body = BodyModel.load("female")
    rng = np.random.default_rng(0)
    clip = MotionClip(
        global_orient=rng.normal(size=(5, 3)),
        body_pose=rng.normal(scale=0.4, size=(5, 21, 3)),
        transl=rng.normal(size=(5, 3)),
        shape=Shape("female", betas=rng.normal(size=10)),
    )
    track = bone_track(clip, body)
    np.testing.assert_allclose(track.positions, clip_joints(clip, body).numpy(), atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(track.wxyz, axis=-1), 1.0, atol=1e-5)


def test_one_body_regenerated_alone_matches_the_batch() -> None:
    """The studio's noise rows make a slider edit's single-body call reproduce that body's motion in the
    batch, locked noise or not, so only the shape differs."""
    from studio.lineup import BodyState
    from studio.panels.condition_panel import ConditionSpec
    from studio.sampling import noise_for

    model = Odoriko.untrained()
    bodies = [
        BodyState(uid=uid, shape=Shape(gender), color=(0, 0, 0), noise_seed=uid)
        for uid, gender in enumerate(("female", "male"))
    ]
    for lock in (True, False):
        spec = ConditionSpec(
            mode="text",
            text="a person waves",
            music=None,
            num_frames=30,
            steps=2,
            guidance=2.5,
            guidance_min_timestep=0,
            shape_guidance=False,
            smoothing=0.75,
            raw=False,
            sampler="unipc",
            seed=7,
            lock_noise=lock,
        )

        def run(group: list[BodyState], spec: ConditionSpec = spec) -> list[MotionClip]:
            return model.generate(
                text=spec.text,
                shapes=[body.shape for body in group],
                num_frames=30,
                steps=2,
                noise=noise_for(spec, group),
            )

        batch, alone = run(bodies), run(bodies[1:])
        np.testing.assert_allclose(alone[0].body_pose, batch[1].body_pose, atol=1e-3)


# ----------------------------------------------------------------------------------------- fixtures
def _browser_missing() -> str | None:
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "Playwright is not installed (pip install playwright)"
    if not CHROMIUM.is_file() and shutil.which(str(CHROMIUM)) is None:
        return f"no chromium at {CHROMIUM} (apt-get install chromium, or set ODORIKO_CHROMIUM)"
    return None


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    reason = _browser_missing()
    if reason is not None:
        if os.environ.get("ODORIKO_REQUIRE_BROWSER") == "1":
            pytest.fail(f"ODORIKO_REQUIRE_BROWSER=1 but {reason}")
        pytest.skip(reason)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        launched = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield launched
        launched.close()


@pytest.fixture(scope="module")
def studio() -> Iterator[object]:
    from studio.server.app import Studio, load_model

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    model, untrained = load_model(None, smpl_dir=None)  # the shipped checkpoint: the pictures show real motion
    running = Studio(model, untrained=untrained, host="127.0.0.1", port=port)
    yield running
    running.stop()


@pytest.fixture(scope="module")
def tab(browser, studio) -> Iterator[tuple[object, Session]]:  # noqa: ANN001
    """One tab that the tests below continue in, in order, as one user would: opening a tab costs
    seconds of software WebGL."""
    page, session = open_tab(browser, studio)
    yield page, session
    page.context.close()


def wait_until(
    condition: Callable[[], object],
    *,
    what: str,
    timeout: float = TIMEOUT_S,
    state: Callable[[], str] | None = None,
) -> None:
    """Poll `condition`; on timeout, say what was awaited and, from `state`, where things stood."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}" + (f"; {state()}" if state else ""))


def click_when_settled(locator) -> None:  # noqa: ANN001
    """Click once the element has stopped moving. A folder opened at the foot of the panel grows and
    scrolls the panel for a while; under load a click in that time can land beside the button."""
    locator.scroll_into_view_if_needed()
    previous = None
    deadline = time.monotonic() + TIMEOUT_S
    while (box := locator.bounding_box()) != previous and time.monotonic() < deadline:
        previous = box
        locator.page.wait_for_timeout(250)
        locator.scroll_into_view_if_needed()
    locator.click()


def open_tab(  # noqa: ANN001
    browser, studio, *, viewport: dict[str, int] = VIEWPORT, received: list[bytes] | None = None
) -> tuple[object, Session]:
    """A new browser context (its own session) with the studio loaded, and that session. `received`
    collects every WebSocket frame the page receives."""
    before = set(studio.sessions)
    context = browser.new_context(viewport=viewport, accept_downloads=True)
    page = context.new_page()
    page.set_default_timeout(TIMEOUT_S * 1000)  # software WebGL on a loaded CPU answers slowly
    if received is not None:
        page.on("websocket", lambda socket: socket.on("framereceived", received.append))
    page.goto(studio.url)
    page.get_by_role("button", name="Generate").wait_for(timeout=180_000)  # software WebGL beside a busy tab
    wait_until(lambda: set(studio.sessions) - before, what="the tab's session")
    (client_id,) = set(studio.sessions) - before
    page.wait_for_timeout(1000)  # the first meshes reach the canvas
    from playwright.sync_api import Error as PlaywrightError

    with contextlib.suppress(PlaywrightError):  # the software-WebGL warning, if it shows within seconds
        page.locator(".mantine-Notification-root button").first.click(timeout=5_000)
    return page, studio.sessions[client_id]


def row(page, label: str):  # noqa: ANN001, ANN201 - Playwright objects
    """The row of a viser GUI control with this label: the label and its input side by side."""
    text = page.locator("label").filter(has_text=re.compile(f"^{re.escape(label)}$")).first
    return text.locator("xpath=ancestor::div[contains(@class, 'mantine-Flex-root')][1]")


def set_number(page, label: str, value: float) -> None:  # noqa: ANN001
    """Type into the number box beside a slider, as a user would for an exact value."""
    box = row(page, label).locator("input[type=text]")
    box.fill(str(value))
    box.press("Enter")


def on_top(page, locator) -> bool:  # noqa: ANN001
    """Whether the element is inside the window and is what the page shows at its centre (not covered)."""
    box = locator.first.bounding_box()
    if box is None:
        return False
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    inside = 0 <= y <= page.viewport_size["height"] and 0 <= x <= page.viewport_size["width"]
    return inside and page.evaluate(
        "([x, y, target]) => target.contains(document.elementFromPoint(x, y))", [x, y, locator.first.element_handle()]
    )


UPLOT_STATE = """() => Object.values(window.__viserTestpoints?.uplots ?? {}).map((entry) => ({
    x: [entry.chart.scales.x.min, entry.chart.scales.x.max], y: [entry.chart.scales.y.min, entry.chart.scales.y.max],
    data: entry.chart.data.map((a) => Array.from(a)),
}))"""
"""What each chart in the page holds and the x and y ranges it draws, from viser's uPlot testpoint."""


def scene_shot(page, name: str | None) -> np.ndarray:  # noqa: ANN001
    """Screenshot the whole page (into docs/images when named) and return the 3D view's pixels."""
    from PIL import Image

    IMAGES.mkdir(parents=True, exist_ok=True)
    data = page.screenshot(path=None if name is None else str(IMAGES / f"studio_{name}.png"))
    pixels = np.asarray(Image.open(io.BytesIO(data)).convert("RGB"), dtype=np.int16)
    return pixels[SCENE_CLIP["y"] : SCENE_CLIP["height"], SCENE_CLIP["x"] : SCENE_CLIP["width"]]


def changed_fraction(first: np.ndarray, second: np.ndarray) -> float:
    """Share of the 3D view's pixels that changed by more than 12 levels: the hemisphere light shades a
    moved limb with less contrast than viser's environment map did (a jump's frames 5 and 45 changed
    0.0022 of the view by more than 24, against the tests' 0.002), and identical frames change none."""
    return float((np.abs(first - second).max(axis=-1) > 12).mean())


def _coloured(pixels: np.ndarray, colour: tuple[int, int, int]) -> np.ndarray:
    """Saturated pixels with a body colour's hue: shading changes brightness, not the channel ratios much."""
    pixels = pixels.astype(np.float64) + 1.0
    target = np.asarray(colour, dtype=np.float64) + 1.0
    chroma = pixels / pixels.sum(axis=-1, keepdims=True) - target / target.sum()
    saturated = pixels.max(axis=-1) - pixels.min(axis=-1) > 40  # not the grey floor, the sky or the labels
    return saturated & (np.abs(chroma).max(axis=-1) < 0.05)


def coloured_pixels(pixels: np.ndarray, colour: tuple[int, int, int]) -> int:
    return int(_coloured(pixels, colour).sum())


def coloured_column(pixels: np.ndarray, colour: tuple[int, int, int]) -> float:
    """The mean column of a body colour's pixels: where across the view that body stands."""
    return float(np.nonzero(_coloured(pixels, colour))[1].mean())


def sent_frame(session: Session) -> int | None:
    """The frame in the last time label the server sent the page (None before there is motion)."""
    match = re.search(r"· frame (\d+)$", session.viewport.panel.time.content)
    return None if match is None else int(match.group(1))


def pause_at(page, session: Session, frame: int) -> None:  # noqa: ANN001
    """Pause and type a frame, then wait until the server's clock stands at it and the browser shows it:
    only then is a screenshot the state the server reports.

    Typing the number the box already holds sends nothing, and under load the page trails the server by
    seconds. So after pausing, the page first catches up with the last frame the server sent (no playing
    frame is still on its way to the box); if that is the frame already, a number two away is typed first
    (two: a paused seek makes the server re-send the scrubber one frame off and back,
    `PlaybackPanel.resync`). Each wait is for its event: the clock paused at the frame (a result delivered
    meanwhile restarts playback from 0), then the page's label. Under load a typed frame has been seen
    never to reach the server (no update arrived while the page and the clock stood at the frame before),
    so an attempt that misses an event in time is made again, with a warning that says where the clock
    and the page stood: a lost update shows in the log rather than being hidden or fatal. Three missed
    attempts are a hang."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    clock = session.viewport.clock

    def shown(number: int) -> None:
        page.get_by_text(re.compile(rf"· frame {number}$")).wait_for(timeout=SHOW_WAIT_S * 1000)

    def typed(number: int) -> None:
        set_number(page, "Frame", number)
        wait_until(lambda: clock.frame == number and not clock.playing, what=f"frame {number}", timeout=SEEK_WAIT_S)
        shown(number)

    seen: list[str] = []
    for attempt in range(3):
        try:
            if clock.playing:
                page.get_by_role("button", name="Pause").click()
                wait_until(lambda: not clock.playing, what="pause", timeout=SEEK_WAIT_S)
            last = sent_frame(session)
            if last is not None:
                shown(last)
            if last == frame and clock.frame == frame:
                break
            if last == frame:
                typed(frame - 2 if frame >= 2 else frame + 2)
            typed(frame)
            break
        except (AssertionError, PlaywrightTimeout) as error:
            state = "playing" if clock.playing else "paused"
            page_shows = page.get_by_text(re.compile(r"· frame \d+$")).all_inner_texts()
            seen.append(
                f"attempt {attempt + 1}: {str(error).splitlines()[0]}; the clock was at frame {clock.frame} "
                f"({state}), the page showed {page_shows}, the server sent {session.viewport.panel.time.content!r}"
            )
            warnings.warn(f"frame {frame} not reached; {seen[-1]}", stacklevel=2)
    else:
        raise AssertionError(f"never paused at frame {frame}: " + "; ".join(seen))
    page.wait_for_timeout(500)


# ------------------------------------------------------------------------------------------- browser
def test_two_tabs_keep_their_own_state(tab, browser, studio) -> None:  # noqa: ANN001
    """A second tab starts fresh; what either tab does leaves the other as it was. (First in the file: a
    tab opened while another has been working for a while can take a minute to load in software WebGL.)"""
    first, first_session = tab
    second, second_session = open_tab(browser, studio, viewport={"width": 1000, "height": 700})
    assert first_session is not second_session and second_session.condition is None

    set_number(second, "Duration (s)", 2)
    row(second, "Prompt").locator("input").fill("a person waves")
    second.get_by_role("button", name="Generate").click()
    wait_until(
        lambda: second_session.lineup.bodies[0].clip is not None and second_session.viewport.clock.playing,
        what="the second tab's motion",
    )
    assert len(second_session.lineup.bodies) == 1 and second_session.condition.text == "a person waves"
    assert first_session.condition is None and first_session.lineup.bodies[0].clip is None

    first.get_by_role("tab", name="Bodies").click()
    first.get_by_role("button", name="Add", exact=True).click()
    wait_until(lambda: len(first_session.lineup.bodies) == 2, what="the first tab's new body")
    assert len(second_session.lineup.bodies) == 1 and second_session.lineup.bodies[0].clip.num_frames == 40
    first.get_by_role("button", name="Remove", exact=True).click()
    wait_until(lambda: len(first_session.lineup.bodies) == 1, what="the first tab's body to go")
    first.get_by_role("tab", name="Condition").click()
    second.context.close()
    wait_until(lambda: second_session.key not in studio.sessions, what="the closed tab's session to end")


def test_generate_edit_add_export_sweep(tab, studio, monkeypatch) -> None:  # noqa: ANN001
    page, session = tab
    scene_shot(page, "01_start")
    assert session.lineup.bodies[0].clip is None

    # A prompt and Generate give an animated body.
    row(page, "Prompt").locator("input").fill("a person jumps in place twice")
    set_number(page, "Duration (s)", 3)
    page.get_by_text("View", exact=True).click()  # "In place" keeps the jumping body in its lane
    row(page, "In place").locator("input[type=checkbox]").check()
    page.get_by_role("button", name="Generate").click()
    wait_until(lambda: session.lineup.bodies[0].clip is not None, what="the generated motion")
    clip = session.lineup.bodies[0].clip
    assert clip.num_frames == 60 and clip.metadata["prompt"] == "a person jumps in place twice"
    wait_until(lambda: session.viewport.clock.playing, what="playback")
    # Two frames that differ for this motion whatever the checkpoint's timing: the pelvis lowest and
    # highest (fixed frames 5 and 45 both caught a run-23 jumper standing, 0.2 % of the view apart).
    heights = clip.transl[:, 2]
    early_frame, late_frame = sorted((int(np.argmin(heights)), int(np.argmax(heights))))
    pause_at(page, session, early_frame)
    early = scene_shot(page, "02_generated_low")
    pause_at(page, session, late_frame)
    # The frame's label can show before its bone poses are drawn (a software-WebGL page under load draws
    # seconds late), so the view is read again until it changes, for as long as a draw may take.
    deadline = time.monotonic() + SHOW_WAIT_S
    late = scene_shot(page, None)
    while changed_fraction(early, late) <= 0.002 and time.monotonic() < deadline:
        page.wait_for_timeout(250)
        late = scene_shot(page, None)
    late = scene_shot(page, "03_generated_high")
    assert changed_fraction(early, late) > 0.002, "two playback frames look the same"

    # Dragging a β slider regenerates this body's motion under the same condition and noise.
    page.get_by_role("tab", name="Bodies").click()
    thumb = row(page, "β0 size").locator("[role=slider]")
    box = thumb.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    page.mouse.move(box["x"] + 60, box["y"] + box["height"] / 2, steps=6)
    page.mouse.up()
    wait_until(
        lambda: session.lineup.bodies[0].clip is not clip and session.lineup.bodies[0].clip.shape.betas[0] > 0.5,
        what="the regenerated motion",
    )
    wait_until(
        lambda: session.shape_edits.latencies and session.tab.cancel_button.disabled, what="the last edit's motion"
    )
    edited = session.lineup.bodies[0].clip
    assert edited.metadata["prompt"] == clip.metadata["prompt"] and edited.num_frames == clip.num_frames
    assert not np.allclose(edited.body_pose, clip.body_pose)
    pause_at(page, session, late_frame)
    after_edit = scene_shot(page, "04_after_beta_edit")
    assert changed_fraction(late, after_edit) > 0.002
    colour = session.lineup.bodies[0].color  # the edited body stays in its lane, whatever its new size
    assert abs(coloured_column(after_edit, colour) - coloured_column(late, colour)) < 40

    # Add: a second body, in its own colour, under the same condition.
    page.get_by_role("button", name="Add", exact=True).click()
    wait_until(
        lambda: len(session.lineup.bodies) == 2 and session.lineup.bodies[1].clip is not None, what="the second body"
    )
    assert session.lineup.bodies[1].clip.metadata["prompt"] == clip.metadata["prompt"]
    page.wait_for_timeout(1500)
    two = scene_shot(page, "05_two_bodies")
    assert coloured_pixels(two, session.lineup.bodies[1].color) > 150, "the second body is not visible"
    assert coloured_pixels(two, session.lineup.bodies[0].color) > 150, "the first body is not visible"

    # Export: the selected body as an AMASS-style npz that loads back.
    page.get_by_role("tab", name="Export").click()
    with page.expect_download(timeout=TIMEOUT_S * 1000) as download:
        page.get_by_role("button", name="Download selected body").click()
    saved = Path(download.value.path())
    assert download.value.suggested_filename.endswith(".npz")
    loaded = load_npz(saved)
    assert isinstance(loaded, MotionClip) and loaded.num_frames == 60
    assert loaded.shape == session.lineup.bodies[1].clip.shape
    np.testing.assert_allclose(loaded.body_pose, session.lineup.bodies[1].clip.body_pose, atol=1e-6)

    # Sweep: three bodies along β0 from the selected body, in ONE generate call (the README picture).
    calls: list[int] = []
    generate = studio.model.generate

    def counting(**kwargs):  # noqa: ANN003, ANN202
        calls.append(len(kwargs["shapes"]))
        return generate(**kwargs)

    monkeypatch.setattr(studio.model, "generate", counting)
    page.get_by_role("tab", name="Bodies").click()
    page.get_by_text("Sweep", exact=True).click()
    click_when_settled(page.get_by_role("button", name="Generate sweep"))
    wait_until(  # and delivered whole: the clips are set before playback restarts from frame 0
        lambda: (
            len(session.lineup.bodies) == 3
            and all(body.clip is not None for body in session.lineup.bodies)
            and session.tab.cancel_button.disabled
        ),
        what="the sweep's three bodies",
        state=lambda: (
            f"bodies with motion {[body.clip is not None for body in session.lineup.bodies]}, generate "
            f"calls {calls}, status {session.tab.status.content!r}"
        ),
    )
    assert calls == [3]
    assert [body.shape.betas[0] for body in session.lineup.bodies] == pytest.approx([-2.0, 0.0, 2.0])
    assert {body.shape.gender for body in session.lineup.bodies} == {"male"}  # the selected body's gender
    pause_at(page, session, 20)
    shot = scene_shot(page, "06_sweep_three_bodies")
    for body in session.lineup.bodies:
        assert coloured_pixels(shot, body.color) > 100, f"body {body.uid} is not visible"


def test_measures_sweep_plot_undo_and_project(tab, tmp_path) -> None:  # noqa: ANN001
    """After the sweep: the Measures table and the plot against the swept β, Undo of the sweep, and a
    project saved, the row changed, the project opened again and equal."""
    page, session = tab
    page.get_by_role("tab", name="Bodies").click()
    measures = page.get_by_role("columnheader", name="steps/min")
    measures.wait_for(timeout=TIMEOUT_S * 1000)
    choose(page, "Plot", "height (m)")  # the default, stride, does not apply to jumps in place: a note says so
    wait_until(lambda: len(session.bodies_panel.plot.data[0]) == 3, what="the plot's three points")
    page.locator(".uplot").first.wait_for(timeout=TIMEOUT_S * 1000)
    xs, heights = session.bodies_panel.plot.data
    assert list(xs) == pytest.approx([-2.0, 0.0, 2.0]) and heights[0] < heights[2]  # β0 is size
    pause_at(page, session, 20)
    wait_until(  # the chart is rebuilt when its series change: wait for the one drawing these points
        lambda: [chart["data"] for chart in page.evaluate(UPLOT_STATE)] == [[list(xs), list(heights)]],
        what="the browser's chart of the three points",
        state=lambda: str(page.evaluate(UPLOT_STATE)),
    )
    # The panel scrolls down to the plot (the page's own call: Playwright's waits for a box that holds
    # still for two animation frames, which a page drawing six frames a second rarely gives).
    page.locator(".uplot").first.evaluate("element => element.scrollIntoView({block: 'center'})")
    page.wait_for_timeout(500)
    scene_shot(page, "09_sweep_plot")
    for control in (page.get_by_role("button", name=re.compile(r"^(Play|Pause)$")), page.get_by_text("frame 20")):
        assert on_top(page, control), "the timeline scrolled out of view with the panel"

    def scales_are_the_servers() -> bool:
        """The chart draws the range the server set for these points on both axes (viser's own auto x
        scale once kept a stale zoom, [0, 2] for points at -2, 0, 2; a NaN scale draws the chart blank)."""
        chart = page.evaluate(UPLOT_STATE)[0]
        return all(chart[axis] == pytest.approx(list(session.bodies_panel.plot.scales[axis]["range"])) for axis in "xy")

    wait_until(
        scales_are_the_servers,
        what="the chart's scales to be the server's range for the three points",
        state=lambda: f"{page.evaluate(UPLOT_STATE)} vs {session.bodies_panel.plot.scales}",
    )
    x_min, x_max = page.evaluate(UPLOT_STATE)[0]["x"]
    assert x_min < -2.0 and x_max > 2.0

    # The measures leave as CSV: one row per body with its β, the figures the plot draws.
    with page.expect_download(timeout=TIMEOUT_S * 1000) as download:
        click_when_settled(page.get_by_role("button", name="Download the measures (CSV)"))
    rows = list(csv.DictReader(io.StringIO(Path(download.value.path()).read_text())))
    assert [float(row["beta0_size"]) for row in rows] == pytest.approx([-2.0, 0.0, 2.0])
    assert [float(row["height_m"]) for row in rows] == pytest.approx(list(heights), rel=1e-5)

    before_sweep = 2
    click_when_settled(page.get_by_role("button", name="Undo", exact=True))
    wait_until(lambda: len(session.lineup.bodies) == before_sweep, what="the row before the sweep")
    click_when_settled(page.get_by_role("button", name="Redo", exact=True))  # the sweep again, then not
    wait_until(lambda: len(session.lineup.bodies) == 3, what="the sweep brought back by Redo")
    page.get_by_text(re.compile(r"^Redone: Sweep of β0 size over 3 bodies")).wait_for(timeout=TIMEOUT_S * 1000)
    click_when_settled(page.get_by_role("button", name="Undo", exact=True))
    wait_until(lambda: len(session.lineup.bodies) == before_sweep, what="the row before the sweep, again")

    # Keys, pressed in the page with no control focused: Space plays and pauses, → steps one frame.
    page.evaluate("document.activeElement && document.activeElement.blur()")
    playing = session.viewport.clock.playing
    page.keyboard.press("Space")
    wait_until(lambda: session.viewport.clock.playing != playing, what="Space to toggle playback")
    if session.viewport.clock.playing:
        page.keyboard.press("Space")
        wait_until(lambda: not session.viewport.clock.playing, what="Space to pause")
    frame = session.viewport.clock.frame
    page.keyboard.press("ArrowRight")
    wait_until(lambda: session.viewport.clock.frame == frame + 1, what="→ to step one frame")

    # A β typed right after choosing another body edits that body (viser handles the two values on a pool
    # of threads; the selection's loading of the new body's shape overwrote the typed value).
    other = next(body for body in session.lineup.bodies if body.uid != session.lineup.selected)
    choose(page, "Selected", session.lineup.title(session.lineup.index(other.uid), other))
    set_number(page, f"β2 {session.lineup.beta_names[2]}", 0.7)
    wait_until(lambda: other.shape.betas[2] == pytest.approx(0.7), what="β2 on the body just selected")
    assert session.lineup.selected == other.uid
    click_when_settled(page.get_by_role("button", name="Undo", exact=True))
    wait_until(lambda: session.lineup.find(other.uid).shape.betas[2] == 0.0, what="the edit undone")

    def row_state() -> list[tuple]:
        return [
            (b.shape, b.color, None if b.clip is None else b.clip.body_pose.tobytes()) for b in session.lineup.bodies
        ]

    saved_state = row_state()
    page.get_by_role("tab", name="Export").click()
    with page.expect_download(timeout=TIMEOUT_S * 1000) as download:
        page.get_by_role("button", name="Save project").click()
    assert download.value.suggested_filename.endswith(".odoriko")
    project = tmp_path / "take.odoriko"
    shutil.copy(download.value.path(), project)
    page.get_by_role("tab", name="Bodies").click()
    page.get_by_role("button", name="Remove", exact=True).click()
    wait_until(lambda: len(session.lineup.bodies) == before_sweep - 1, what="the removed body")
    page.get_by_role("tab", name="Export").click()
    page.locator("input[type=file][accept*='.odoriko']").set_input_files(project)
    wait_until(lambda: row_state() == saved_state, what="the opened project's row")
    page.get_by_text("Opened a project of 2 bodies").wait_for(timeout=TIMEOUT_S * 1000)


@pytest.mark.slow  # about 4 min of software WebGL: a 6 s walk in two camera views, then a reload
def test_a_walk_stays_in_view_and_a_reload_restores(browser, studio) -> None:  # noqa: ANN001
    """A walk is framed to its last step (and followed, with Follow), and reloading the tab offers its
    row back: Restore brings every body and motion back."""
    page, session = open_tab(browser, studio)
    try:
        row(page, "Prompt").locator("input").fill("a person walks forward")
        set_number(page, "Duration (s)", 6)
        page.get_by_role("button", name="Generate").click()
        wait_until(lambda: session.lineup.bodies[0].clip is not None, what="the walk")
        body = session.lineup.bodies[0]
        travel = np.linalg.norm(body.clip.transl[-1, :2] - body.clip.transl[0, :2])
        last = body.clip.num_frames - 1
        for view in ("Frame all", "Follow"):  # Frame all is the default: a new motion is framed by it
            if view != "Frame all":
                page.get_by_text("View", exact=True).click()
                choose(page, "Camera", view)
                page.get_by_text("View", exact=True).click()
            for frame in (0, last):
                pause_at(page, session, frame)
                page.wait_for_timeout(1500)  # the camera's move reaches the canvas
                name = f"10_walk_{view.lower().replace(' ', '_')}_last_frame" if frame == last else None
                shot = scene_shot(page, name)
                assert coloured_pixels(shot, body.color) > 150, f"{view}: the walker left the view at frame {frame}"
        before = [(b.shape, b.clip.body_pose.tobytes()) for b in session.lineup.bodies]
        old_key = session.key
        page.reload()
        page.get_by_role("button", name="Generate").wait_for(timeout=180_000)
        wait_until(lambda: old_key not in studio.sessions and len(studio.sessions) >= 1, what="the reloaded tab")
        restore = page.get_by_role("button", name=re.compile("Restore the last closed tab"))
        restore.wait_for(timeout=TIMEOUT_S * 1000)
        (session,) = [s for s in studio.sessions.values() if s.projects._restore_button.visible]
        restore.click()
        wait_until(
            lambda: (
                [(b.shape, b.clip is not None and b.clip.body_pose.tobytes()) for b in session.lineup.bodies] == before
            ),
            what="the restored row",
        )
        assert travel > 1.0, f"the walk travelled {travel:.2f} m: too little to test framing"
    finally:
        page.context.close()


def bone_updates(frame: bytes | str) -> dict[tuple[str, int, str], tuple[float, ...]]:
    """The bone poses in one WebSocket frame from viser: (node, bone, "wxyz" or "position") → value.
    viser's frame: decompressed and compressed lengths (8 bytes each), then zstd-compressed msgpack."""
    import msgspec
    import zstandard

    if isinstance(frame, str):
        return {}
    size = int.from_bytes(frame[8:16], "little")
    payload = msgspec.msgpack.decode(zstandard.ZstdDecompressor().decompress(frame[16 : 16 + size]))
    updates = {}
    for message in payload["messages"]:
        for kind, field in (("SetBoneOrientationMessage", "wxyz"), ("SetBonePositionMessage", "position")):
            if message.get("type") == kind:
                updates[(message["name"], message["bone_index"], field)] = tuple(message[field])
    return updates


def test_the_skeleton_reaches_the_page_with_the_mesh_s_pose_in_every_frame(browser, studio) -> None:  # noqa: ANN001
    """What the page receives while playing: every bone pose sent to a body's mesh comes in the same
    WebSocket frame as the same pose for its skeleton, so the page cannot draw the two from different
    frames (`test_studio_scene.py` checks that sticks so posed run within 2 cm of the joints)."""
    received: list[bytes] = []
    page, session = open_tab(browser, studio, received=received)
    try:
        row(page, "Prompt").locator("input").fill("a person walks forward")
        set_number(page, "Duration (s)", 2)
        page.get_by_role("button", name="Generate").click()
        wait_until(lambda: session.lineup.bodies[0].clip is not None, what="the walk")
        page.get_by_text("View", exact=True).click()
        row(page, "Skeleton").locator("input[type=checkbox]").check()
        wait_until(lambda: session.viewport.panel.skeleton.value, what="the skeleton shown")
        page.wait_for_timeout(1000)
        received.clear()
        if not session.viewport.clock.playing:
            page.get_by_role("button", name="Play").click()
        page.wait_for_timeout(4000)
        frames = [updates for updates in map(bone_updates, received) if updates]
        checked = 0
        for updates in frames:
            for (node, bone, field), value in updates.items():
                if node.endswith("/mesh") and f"{node[: -len('mesh')]}skeleton" in {n for n, _, _ in updates}:
                    assert updates[(f"{node[: -len('mesh')]}skeleton", bone, field)] == value, (node, bone, field)
                    checked += 1
        playing_frames = sum(any(n.endswith("/mesh") for n, _, _ in updates) for updates in frames)
        assert playing_frames >= 10 and checked >= 10 * 24, (playing_frames, checked)
        assert all(  # and no frame moved a mesh without its skeleton
            any(n == f"{node[: -len('mesh')]}skeleton" for n, _, _ in updates)
            for updates in frames
            for node, _, _ in updates
            if node.endswith("/mesh")
        )
    finally:
        page.context.close()


def beat_track(path: Path, *, seconds: float = 4.0, bpm: float = 120.0) -> Path:
    """A tone with a noise burst on every beat: something with a tempo to dance to."""
    import soundfile

    rate = 22050
    samples = 0.2 * np.sin(2 * np.pi * 220 * np.arange(int(seconds * rate)) / rate)
    burst = np.random.default_rng(0).normal(scale=0.8, size=800)
    for beat in np.arange(0.0, seconds, 60.0 / bpm):
        start = int(beat * rate)
        samples[start : start + burst.size] += burst[: samples.size - start]
    soundfile.write(path, samples.astype(np.float32), rate)
    return path


def walking_keypoints(path: Path, *, frames: int = 40) -> Path:
    """OpenPose-18 pixels of a stick figure swinging its arms, every joint seen."""
    base = np.array(
        [
            [0, -160],
            [0, -130],
            [-30, -130],
            [-45, -90],
            [-50, -50],
            [30, -130],
            [45, -90],
            [50, -50],
            [-20, -40],
            [-22, 20],
            [-24, 80],
            [20, -40],
            [22, 20],
            [24, 80],
            [-6, -166],
            [6, -166],
            [-12, -162],
            [12, -162],
        ],
        dtype=np.float64,
    ) + [320.0, 240.0]
    swing = np.sin(np.linspace(0.0, 4.0 * np.pi, frames))[:, None] * 25.0
    points = np.repeat(base[None], frames, axis=0)
    points[:, [4, 7], 1] += np.concatenate([swing, -swing], axis=1)
    np.save(path, np.concatenate([points, np.ones((frames, 18, 1))], axis=-1))
    return path


def choose(page, label: str, option: str) -> None:  # noqa: ANN001
    page.get_by_role("combobox", name=label).click()
    page.get_by_role("option", name=option, exact=True).click()


@pytest.mark.slow  # about 3 min: a song's clip, a keypoint estimate, and the board behind it
def test_music_and_estimation(tab, tmp_path) -> None:  # noqa: ANN001
    """Music: an unreadable file gets the encoder's own message; a song's beats show and the audio
    reaches the browser. Keypoints: the estimated body joins the row with its gender probability."""
    page, session = tab
    page.get_by_role("tab", name="Condition").click()
    choose(page, "Mode", "music")
    upload = page.locator("input[type=file][accept='audio/*']")
    broken = tmp_path / "broken.wav"
    broken.write_bytes(b"not audio at all" * 64)
    upload.set_input_files(broken)
    page.get_by_text("Cannot read the audio file broken.wav").wait_for(timeout=TIMEOUT_S * 1000)

    upload.set_input_files(beat_track(tmp_path / "beats.wav"))
    wait_until(lambda: session.conditions.music is not None, what="the song's features")
    assert session.conditions.music.name == "beats.wav" and len(session.conditions.music.beat_frames) >= 5
    set_number(page, "Duration (s)", 3)
    page.get_by_role("button", name="Generate").click()
    wait_until(
        lambda: all(
            body.clip is not None and body.clip.metadata.get("music") == "beats.wav" for body in session.lineup.bodies
        ),
        what="every body's dance",
    )
    assert {body.clip.num_frames for body in session.lineup.bodies} == {60}
    wait_until(lambda: session.viewport.panel.beat_strip.visible, what="the beat strip")
    assert "BPM" in session.viewport.panel.beat_strip.content
    if session.viewport.music.available:  # the song plays in the browser (Playwright's clicks unlock audio), in step

        def audio() -> dict:
            return page.evaluate("() => (window.__VISER_AUDIO__?.engine?.debug() ?? [])[0] ?? {}")

        wait_until(
            lambda: audio().get("playing") and audio().get("contextState") == "running",
            what="the song playing in the browser",
        )
        # A browser starved of CPU can start a track it has just received late, and the server cannot
        # see that. Once loaded, every play starts the song where the clock is: pause and play again.
        page.get_by_role("button", name="Pause").click()
        wait_until(lambda: not session.viewport.clock.playing and not audio().get("playing"), what="the song to pause")
        page.get_by_role("button", name="Play").click()
        wait_until(lambda: session.viewport.clock.playing and audio().get("playing"), what="the song to play again")
        wait_until(
            lambda: abs(audio()["position"] - session.viewport.clock.seconds) < 1.0,
            timeout=15.0,
            what="the song in step with the clock",
        )
        pause_at(page, session, 30)
        wait_until(lambda: not audio().get("playing"), what="the song to pause with the bodies")
    else:
        page.get_by_text("Audio playback not available").wait_for()
        pause_at(page, session, 30)
    scene_shot(page, "07_music")

    choose(page, "Mode", "video / keypoints")
    page.locator("input[type=file][accept*='.npy']").set_input_files(walking_keypoints(tmp_path / "walk.npy"))
    page.get_by_text("Ready to estimate from").wait_for(timeout=TIMEOUT_S * 1000)
    count = len(session.lineup.bodies)
    page.get_by_role("button", name="Estimate shape and motion").click()
    wait_until(
        lambda: len(session.lineup.bodies) == count + 1 and session.lineup.bodies[-1].clip is not None,
        what="the estimated body",
    )
    estimated = session.lineup.bodies[-1]
    assert estimated.male_probability is not None and estimated.clip.num_frames == 40
    assert estimated.shape.gender == ("male" if estimated.male_probability >= 0.5 else "female")
    assert session.lineup.selected == estimated.uid
    pause_at(page, session, 20)
    scene_shot(page, "08_estimated_body")

    # The estimated body exports under its own origin, not the song the panel last held.
    page.get_by_role("tab", name="Export").click()
    with page.expect_download(timeout=TIMEOUT_S * 1000) as download:
        page.get_by_role("button", name="Download selected body").click()
    name = download.value.suggested_filename
    assert name.startswith("estimated_from_walk") and ".wav" not in name and "beats" not in name, name
    exported = load_npz(Path(download.value.path()))
    assert exported.metadata["estimated_from"] == "walk.npy" and "music" not in exported.metadata
    assert float(exported.metadata["male_probability"]) == pytest.approx(estimated.male_probability, abs=1e-3)
    # Its input stands beside it: the keypoints' board, with how much of the input showed a person.
    assert "person seen in 100% of frames" in estimated.input_note
    page.get_by_role("tab", name="Condition").click()


HOSTILE_PROMPT = (
    '<img src=x onerror="window.__odoriko_pwned=1">'
    '<div id="odoriko-cover" style="position:fixed;inset:0;z-index:99999">covered</div> walks'
)


def test_hostile_strings_show_as_text(tab, tmp_path) -> None:  # noqa: ANN001
    """A prompt and upload names made of HTML are shown as the characters typed: no script runs, no
    element they describe appears, and the page stays clickable."""
    page, session = tab

    def injected() -> object:
        return page.evaluate(
            "() => [window.__odoriko_pwned ?? null, document.querySelectorAll('#odoriko-cover, img[src=x]').length]"
        )

    page.get_by_role("tab", name="Condition").click()
    choose(page, "Mode", "text")
    set_number(page, "Duration (s)", 2)
    row(page, "Prompt").locator("input").fill(HOSTILE_PROMPT)
    page.get_by_role("button", name="Generate").click()
    wait_until(
        lambda: (
            session.condition is not None
            and session.condition.text == HOSTILE_PROMPT
            and "Showing" in session.tab.status.content
        ),
        what="the hostile prompt's motion",
    )
    page.get_by_text('onerror="window.__odoriko_pwned=1"', exact=False).first.wait_for(timeout=TIMEOUT_S * 1000)
    assert injected() == [None, 0]

    choose(page, "Mode", "music")
    page.locator("input[type=file][accept='audio/*']").set_input_files(
        {
            "name": '<img src=x onerror="window.__odoriko_pwned=2">.wav',
            "mimeType": "audio/wav",
            "buffer": beat_track(tmp_path / "beats.wav").read_bytes(),
        }
    )
    wait_until(
        lambda: session.conditions.music is not None and "pwned" in session.conditions.music.name,
        what="the hostile song",
    )
    choose(page, "Mode", "video / keypoints")
    page.locator("input[type=file][accept*='.npy']").set_input_files(
        {
            "name": '<img src=x onerror="window.__odoriko_pwned=3">.npy',
            "mimeType": "application/octet-stream",
            "buffer": walking_keypoints(tmp_path / "walk.npy").read_bytes(),
        }
    )
    page.get_by_text("Ready to estimate from").wait_for(timeout=TIMEOUT_S * 1000)
    page.wait_for_timeout(500)
    assert injected() == [None, 0]
    page.get_by_role("tab", name="Bodies").click()  # nothing covers the page: a click still lands
    page.get_by_role("tab", name="Condition").click()
