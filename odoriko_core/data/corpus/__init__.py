"""The procedural, shape-aware motion corpus the demo checkpoint and the tests learn from.

`generate_clip(index, seed=…)` makes one `CorpusSample`; `build_corpus(out_dir, size=…, seed=…)`
writes a reproducible corpus; `load_corpus` / `iter_corpus` read one back. See docs/corpus.md.
"""

from odoriko_core.data.corpus.generate import ALL_FAMILIES, generate_clip
from odoriko_core.data.corpus.sample import CorpusSample
from odoriko_core.data.corpus.store import CorpusManifest, build_corpus, iter_corpus, load_corpus

__all__ = [
    "ALL_FAMILIES",
    "CorpusManifest",
    "CorpusSample",
    "build_corpus",
    "generate_clip",
    "iter_corpus",
    "load_corpus",
]
