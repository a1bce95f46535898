"""early_loss.py's window means over lerobot-train's per-step log lines."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))  # the benchmark scripts import each other

from early_loss import window_means, windows  # noqa: E402


def _line(step: int, **losses: float) -> str:
    rest = " ".join(f"{k}:{v}" for k, v in losses.items())
    return f"INFO ot_train.py:641 step:{step} smpl:16 ep:0 loss:9.0 grdn:1.0 {rest}"


def test_window_means_average_the_named_loss_over_each_window_and_skip_empty_windows():
    log = "\n".join(
        [_line(1, reconstruction_loss=0.9, prior_loss=3.5)]
        + [_line(s, reconstruction_loss=0.5 if s % 2 else 0.3, prior_loss=2.0) for s in range(41, 61)]
    )
    spans = windows(200)
    means = window_means(log, "reconstruction_loss", spans)
    assert means == {"1-1": 0.9, "41-60": 0.4}  # no steps logged past 60: later windows are absent
    assert window_means(log, "prior_loss", spans)["41-60"] == 2.0
    assert window_means(log, "l1_loss", spans) == {}  # a key the log does not hold gives no windows


def test_windows_scale_with_the_run_length_and_end_at_its_last_step():
    assert windows(200) == [(1, 1), (41, 60), (91, 110), (141, 160), (181, 200)]
    assert windows(1000) == [(1, 1), (201, 300), (451, 550), (701, 800), (901, 1000)]
