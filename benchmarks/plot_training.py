"""Draw a run's loss curves (from training_state.json) to a PNG, and print where they plateaued.

    python benchmarks/plot_training.py runs/demo docs/images/training_loss.png [STEP ...]
    python benchmarks/plot_training.py runs/demo+runs/demo2 docs/images/training_loss.png [STEP ...]

Each STEP draws a dashed vertical line: where a resumed run changed its data or objective. Runs joined
with "+" are drawn as one: each later run (warm-started from the one before, `--init-from`) continues
the step count and the wall time where the earlier one stopped.

Plain PIL, so the plot needs nothing beyond the project's dependencies. A curve has plateaued where its
moving average last improved by more than 5 % over the following 20 % of the run.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

COLOURS = {"generation": (214, 96, 77), "estimation": (67, 147, 195), "betas": (120, 120, 120), "gender": (90, 170, 90)}
SIZE, MARGIN = (900, 520), 60


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    window = max(1, min(window, len(values)))
    return np.convolve(values, np.ones(window) / window, mode="valid")


def plateau_step(steps: np.ndarray, values: np.ndarray) -> int:
    smooth = moving_average(values, max(1, len(values) // 20))
    steps = steps[len(steps) - len(smooth) :]
    horizon = max(1, len(smooth) // 5)
    for index in range(len(smooth) - horizon):
        if smooth[index + horizon :].min() > 0.95 * smooth[index]:
            return int(steps[index])
    return int(steps[-1])


def draw(history: dict, out: Path, *, marks: list[int] = ()) -> list[str]:
    steps = np.asarray(history["steps"], dtype=float)
    image = Image.new("RGB", SIZE, "white")
    pen = ImageDraw.Draw(image)
    curves = {name: np.asarray(values, dtype=float) for name, values in history["losses"].items() if name in COLOURS}
    logs = {name: np.log10(np.clip(values, 1e-6, None)) for name, values in curves.items()}
    low = min(values.min() for values in logs.values())
    high = max(values.max() for values in logs.values())
    width, height = SIZE[0] - 2 * MARGIN, SIZE[1] - 2 * MARGIN

    def point(step: float, value: float) -> tuple[float, float]:
        x = MARGIN + width * (step - steps[0]) / max(steps[-1] - steps[0], 1)
        return x, MARGIN + height * (high - value) / max(high - low, 1e-9)

    pen.rectangle([MARGIN, MARGIN, MARGIN + width, MARGIN + height], outline=(0, 0, 0))
    for exponent in range(int(np.floor(low)), int(np.ceil(high)) + 1):
        if low <= exponent <= high:
            _, y = point(steps[0], exponent)
            pen.line([MARGIN, y, MARGIN + width, y], fill=(225, 225, 225))
            pen.text((8, y - 6), f"1e{exponent}", fill=(0, 0, 0))
    for mark in marks:
        x, _ = point(mark, low)
        for y in range(MARGIN, MARGIN + height, 8):
            pen.line([x, y, x, y + 4], fill=(120, 120, 120))
        pen.text((x + 3, MARGIN + height - 14), str(mark), fill=(90, 90, 90))
    pen.text((MARGIN, SIZE[1] - MARGIN + 10), f"step {int(steps[0])}", fill=(0, 0, 0))
    pen.text((MARGIN + width - 80, SIZE[1] - MARGIN + 10), f"step {int(steps[-1])}", fill=(0, 0, 0))
    notes = []
    for row, (name, values) in enumerate(logs.items()):
        smooth = moving_average(values, max(1, len(values) // 50))
        offset = len(values) - len(smooth)
        logged = steps[: len(values)]  # a term logged only while it trained (estimation, say) ends early
        pen.line([point(s, v) for s, v in zip(logged[offset:], smooth, strict=True)], fill=COLOURS[name], width=2)
        pen.text((MARGIN + 10, MARGIN + 10 + 16 * row), f"{name} loss (log10)", fill=COLOURS[name])
        notes.append(
            f"{name}: last {curves[name][-20:].mean():.4f}, plateau from step "
            f"{plateau_step(steps[: len(curves[name])], curves[name])}"
        )
    image.save(out)
    return notes


def chained_history(runs: list[Path]) -> dict:
    """The histories of runs that each started from the one before, on one step and time axis."""
    history: dict = {"steps": [], "seconds": [], "losses": {}}
    step_offset, time_offset = 0, 0.0
    for run in runs:
        meta = json.loads((run / "training_state.json").read_text())
        part = meta["history"]
        history["steps"] += [step + step_offset for step in part["steps"]]
        history["seconds"] += [seconds + time_offset for seconds in part["seconds"]]
        for name, values in part["losses"].items():
            history["losses"].setdefault(name, []).extend(values)
        step_offset += int(meta["step"])
        time_offset = history["seconds"][-1]
    return history


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print(__doc__)
        return 2
    history = chained_history([Path(run) for run in argv[0].split("+")])
    for line in draw(history, Path(argv[1]), marks=[int(step) for step in argv[2:]]):
        print(line)
    print(f"steps {history['steps'][-1]}, wall time {history['seconds'][-1] / 3600:.2f} h")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
