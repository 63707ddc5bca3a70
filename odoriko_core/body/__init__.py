"""Body models: real SMPL files or the bundled procedural body, and the validated `Shape`."""

from odoriko_core.body.files import BodyModelFileError, resolve_body_file
from odoriko_core.body.model import BodyModel, BodyOutput
from odoriko_core.body.shape import GENDERS, NUM_BETAS, Shape

__all__ = ["BodyModel", "BodyModelFileError", "BodyOutput", "GENDERS", "NUM_BETAS", "Shape", "resolve_body_file"]
