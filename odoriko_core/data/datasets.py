"""One registry over the real-dataset loaders, so training can ask for any of them by name and mix them.

| name      | task | root                                   | required options      |
|-----------|------|----------------------------------------|-----------------------|
| amass     | t2m  | AMASS folder                           | humanml3d=<HumanML3D> |
| aistpp    | m2d  | aist_plusplus_final/ (motions/)        |                       |
| finedance | m2d  | FineDance folder (motion/, music_wav/) |                       |
| 3dpw      | v2m  | 3DPW folder (sequenceFiles/)           |                       |
| emdb      | v2m  | EMDB folder (P0 ... P9)                |                       |

Every other option is the loader's keyword argument (see each module and docs/datasets.md).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path

from odoriko_core.data.aistpp import AistPP
from odoriko_core.data.amass import AmassHumanML3D
from odoriko_core.data.emdb import EMDB
from odoriko_core.data.finedance import FineDance
from odoriko_core.data.pw3d import ThreeDPW
from odoriko_core.data.sample import DatasetLoader, DatasetSample

LOADERS: dict[str, type[DatasetLoader]] = {
    loader.name: loader for loader in (AmassHumanML3D, AistPP, FineDance, ThreeDPW, EMDB)
}


def open_dataset(name: str, root: Path | str, **options: object) -> DatasetLoader:
    """The loader for `name` over `root`; iterate it for samples, then read its `skipped` report."""
    if name not in LOADERS:
        raise ValueError(f"unknown dataset {name!r}; known: {', '.join(LOADERS)}")
    return LOADERS[name](Path(root), **options)


def load_dataset(name: str, root: Path | str, **options: object) -> list[DatasetSample]:
    """Every sample of one dataset; skipped files are logged as warnings."""
    return list(open_dataset(name, root, **options))


def open_datasets(
    *,
    amass: Path | None = None,
    humanml3d: Path | None = None,
    aistpp: Path | None = None,
    aistpp_genders: Path | None = None,
    finedance: Path | None = None,
    pw3d: Path | None = None,
    emdb: Path | None = None,
    split: str | None = None,
) -> list[DatasetLoader]:
    """Loaders for the folders a user named (the `odoriko train --amass ... --3dpw ...` flags).

    `split` (e.g. "test", for `odoriko evaluate`) goes to every loader that has splits; EMDB is a test
    set as a whole.

    AMASS needs HumanML3D's captions and HumanML3D needs AMASS's motions, so they come as a pair.
    `aistpp_genders` is a JSON file {"d01": "male", ...}; without it AIST++ dancers have no known shape.
    """
    if (amass is None) != (humanml3d is None):
        raise ValueError("--amass and --humanml3d go together: HumanML3D's captions index AMASS's motions")
    loaders: list[DatasetLoader] = []
    if amass is not None and humanml3d is not None:
        loaders.append(AmassHumanML3D(Path(amass), humanml3d=Path(humanml3d), split=split))
    if aistpp is not None:
        genders = Path(aistpp_genders) if aistpp_genders else None
        loaders.append(AistPP(Path(aistpp), dancer_genders=genders, split=split))
    for loader, root in ((FineDance, finedance), (ThreeDPW, pw3d)):
        if root is not None:
            loaders.append(loader(Path(root), split=split))
    if emdb is not None:
        loaders.append(EMDB(Path(emdb)))
    return loaders


def iter_samples(loaders: Iterable[DatasetLoader]) -> Iterator[DatasetSample]:
    """The samples of several datasets, one dataset after another; each loader keeps its own report."""
    for loader in loaders:
        yield from loader
