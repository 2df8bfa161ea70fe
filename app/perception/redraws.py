"""Redraws: the answer drawn again from copies of the image with a little noise, the best kept.

The tracer's answer is a chaotic function of the pixels: a few grey levels of noise, a change
no one can see, move its percent correct by about ten points per scene (docs/MEASUREMENTS.md,
"The closed loop"). So one answer is one draw from a spread. With ``redraws.copies`` K > 0 the
pipeline traces the image K more times, each from a copy with ``noise_grey_levels`` of seeded
Gaussian noise added, and keeps the draw that leaves the least of the picture's cable on no
trace (:mod:`app.perception.untraced`). Draws within ``tie_share`` of the least share are tied
(most ties are between draws that leave nothing untraced), and of those it keeps the one where
the junction guide, asked along the traces run backwards over the image itself, would have gone
elsewhere at the fewest places (:mod:`app.perception.backward_check`); then the least share,
then the earliest, the image itself first.

Of what a result can tell about itself, the untraced share is the signal that follows its
percent correct across the draws of one scene (a draw that explains more of the picture's
cable is more often right); the number of resolved pairs is not (across draws, more of them
went with a lower percent: where two cables touch, both traces of one can swap onto the other
and meet). Measured in docs/MEASUREMENTS.md, "Redraws".

Every copy's noise comes from ``seed`` and the copy's number: the same image and config give
the same answer.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def noisy_copy(image: np.ndarray, sigma: float, seed: int) -> np.ndarray:
    """``image`` with Gaussian noise of ``sigma`` grey levels added (seeded), clipped to its
    range: a change a person would not see."""
    rng = np.random.default_rng(seed)
    top = 65535.0 if image.dtype == np.uint16 else 255.0
    noisy = image.astype(np.float32) + rng.normal(0.0, sigma, image.shape).astype(np.float32)
    return np.clip(np.round(noisy), 0.0, top).astype(image.dtype)


def copy_seed(seed: int, copy: int) -> int:
    """The noise seed of copy number ``copy`` (1, 2, ...) for the config's ``seed``."""
    return int(seed) * 1_000_003 + int(copy)


def kept_draw(
    untraced_shares: Sequence[float],
    disagreements: Sequence[int] | None = None,
    tie_share: float = 0.0,
) -> int:
    """The index of the draw to keep. Draws whose untraced share is within ``tie_share`` of the
    least are tied; of those, the one with the fewest ``disagreements`` (the backward check's,
    one count per draw, when given), then the least share, then the earliest."""
    if not untraced_shares:
        raise ValueError("no draw to choose from")
    if disagreements is not None and len(disagreements) != len(untraced_shares):
        raise ValueError("one disagreement count per draw")
    least = min(untraced_shares)
    tied = [i for i, s in enumerate(untraced_shares) if s <= least + tie_share]
    count = disagreements if disagreements is not None else [0] * len(untraced_shares)
    return min(tied, key=lambda i: (count[i], untraced_shares[i], i))
