"""`odoriko evaluate`: the paper's tables, read by the frozen evaluators, on held-out conditions.

Sections (each a markdown table in docs/results.md and a dictionary in results.json):

- evaluators: each evaluator's accuracy on held-out *real* clips, the bound every generated row is read against;
- text to motion, the paper's Table 4 in form: real clips, then motion generated for the same held-out
  caption with the true shape, the canonical shape (male, β = 0) and the placeholder token (no shape);
  R-Precision, MM-Dist, FID, Diversity, MultiModality, action-family accuracy and the four shape metrics;
- per family: travel, pelvis range and jump height of real and generated clips;
- music to dance, the same four rows plus shuffled music: FID_k, FID_g, Div_k, Div_g, BAS, beat hits and
  the four shape metrics;
- Table 5: HEA, HSA and MCD by gender for real and generated walks and dances, with Gender Acc;
- physical: float, hover, skating, the lowest vertex, peak joint speed and jitter of the real and every
  generated text and dance row, by family too, and the seam pop of 14 s walks (`motion.physical`);
- shape rules: every rule of docs/corpus.md's table, two bodies from the same noise over several seeds,
  against the corpus's ratio (`evaluation.shape_rules`);
- Table 6: UniPC at 1–50 steps and DDIM at 25, with the time per sample;
- estimation, the paper's shape ablation: the estimated motion on the true shape, a neutral body, zero β
  and the estimated shape: MPJPE, PA-MPJPE, PVE and acceleration error (24-joint protocol, root-relative).

Held-out conditions come from corpus indices past the training corpus (index ≥ `first_index`) in the
held-out split, whose captions use held-out templates only. Two disjoint sets are drawn: A conditions
the generator, B is the real reference of every FID, so the real row's FID is real-vs-real, not 0.
Generated rows of one condition share their noise; a repeat changes the seed. With two or more repeats
a value is their mean ± the half-width of the 95 % interval (1.96 · s / √n, the paper's form).
"""

from odoriko_core.evaluation.results.heldout import Condition, HeldOut, ResultsConfig, collect, collect_datasets
from odoriko_core.evaluation.results.run import run_protocol

__all__ = ["Condition", "HeldOut", "ResultsConfig", "collect", "collect_datasets", "run_protocol"]
