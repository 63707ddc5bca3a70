"""FBX, the format engines and DCC tools ask for most, written by Blender's own FBX exporter.

No maintained Python library writes skinned, animated FBX, and the format is closed; Blender's exporter
is what studios already trust. So the body goes out as this project's GLB (the same mesh, skin, bone
names, root bone and motion, `gltf.py`) and Blender, run headless as a separate program, imports it at
the clip's frame rate and exports FBX with no leaf bones and the motion baked per frame. Blender is
found on PATH or at `$ODORIKO_BLENDER`; without it, FBX export is one clear error.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

__all__ = ["BLENDER_VARIABLE", "blender_executable", "fbx_from_glb"]

BLENDER_VARIABLE = "ODORIKO_BLENDER"
BLENDER_TIMEOUT_S = 600.0

# Run inside Blender. `numpy.bool` is a shim for Debian's Blender 3.4, whose glTF importer still uses the
# alias numpy 1.24 removed.
_SCRIPT = """
import sys, bpy, numpy
numpy.bool = bool
source, target, fps = sys.argv[sys.argv.index("--") + 1 :]
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps, scene.render.fps_base = int(fps), 1.0
bpy.ops.import_scene.gltf(filepath=source)
ends = [action.frame_range[1] for action in bpy.data.actions]
scene.frame_start, scene.frame_end = 0, int(max(ends, default=0))
bpy.ops.export_scene.fbx(
    filepath=target, add_leaf_bones=False, bake_anim=True, bake_anim_use_all_actions=False,
    bake_anim_use_nla_strips=False, use_custom_props=True, axis_forward="-Z", axis_up="Y",
)
"""


def blender_executable() -> str | None:
    """Blender's program: `$ODORIKO_BLENDER`, else `blender` on PATH; None when there is neither."""
    named = os.environ.get(BLENDER_VARIABLE)
    if named:
        return named if Path(named).is_file() else None
    return shutil.which("blender")


def fbx_from_glb(glb: bytes, target: Path, *, fps: float) -> None:
    """Write `target` as the FBX of the GLB `glb`, at `fps` frames a second (rounded to a whole number:
    FBX scenes run at whole rates)."""
    blender = blender_executable()
    if blender is None:
        raise RuntimeError(
            f"FBX export needs Blender: install it (apt install blender, or blender.org) or set ${BLENDER_VARIABLE}"
        )
    with tempfile.TemporaryDirectory(prefix="odoriko-fbx-") as folder:
        source, written = Path(folder) / "body.glb", Path(folder) / "body.fbx"
        source.write_bytes(glb)
        command = [blender, "-b", "--factory-startup", "--python-expr", _SCRIPT, "--", str(source), str(written)]
        try:
            run = subprocess.run(
                [*command, str(max(1, round(fps)))], capture_output=True, text=True, timeout=BLENDER_TIMEOUT_S
            )
        except subprocess.TimeoutExpired as error:
            raise RuntimeError(f"Blender took over {BLENDER_TIMEOUT_S:.0f} s to write the FBX") from error
        if run.returncode != 0 or not written.is_file():
            last = (run.stderr or run.stdout).strip().splitlines()[-3:]
            raise RuntimeError(f"Blender could not write the FBX: {' / '.join(last) or 'no output'}")
        shutil.copyfile(written, target)
