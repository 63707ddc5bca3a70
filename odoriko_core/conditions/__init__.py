"""Condition encoders: text, music, keypoints and video, behind one interface (`ConditionEncoder`).

Each turns a user input into an `EncodedCondition`; heavy dependencies (transformers, librosa,
MediaPipe) are imported only when an encoder is built or used.
"""

from odoriko_core.conditions.base import (
    ConditionEncoder,
    ConditionInputError,
    EncodedCondition,
    Modality,
    PaddedConditions,
    stack_conditions,
)
from odoriko_core.conditions.keypoints import (
    KeypointEncoder,
    body25_to_openpose18,
    normalize_keypoints,
    read_keypoint_array,
    read_openpose_json_folder,
    resample_keypoints,
)
from odoriko_core.conditions.music import MusicEncoder, load_audio
from odoriko_core.conditions.text import TextEncoder
from odoriko_core.conditions.video import VideoEncoder, blazepose_to_openpose18

__all__ = [
    "PaddedConditions",
    "ConditionEncoder",
    "ConditionInputError",
    "EncodedCondition",
    "KeypointEncoder",
    "Modality",
    "MusicEncoder",
    "TextEncoder",
    "VideoEncoder",
    "blazepose_to_openpose18",
    "body25_to_openpose18",
    "load_audio",
    "normalize_keypoints",
    "read_keypoint_array",
    "read_openpose_json_folder",
    "resample_keypoints",
    "stack_conditions",
]
