"""Training of the conditional VAE on a grasp set with torch (the `train` extra).

The conditional VAE of the paper (Sec. III and IV-A): postures conditioned on the grasp
size and the one-hot grasp type, after Dimou et al., ICRA 2021 (the paper's posture model).

Encoder: [posture (7), condition] -> 64 ReLU -> mean and log-variance of a 2-d latent.
Decoder: [latent (2), condition] -> 64 ReLU -> posture (7). The condition is the one-hot
grasp type followed by the grasp size. Postures and size are standardised with the
training rows' mean and deviation; the exporter folds that into the decoder's weights.
Loss = MSE (standardised postures) + ``kl_weight`` * KL(q(z|x, c) || N(0, I)).
Training runs on one thread so that the same seed gives the same weights on any machine.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Any, Literal, TextIO

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from synergy.dataset import GraspSet
from synergy.grasps import clip_posture, full_q
from synergy.kinematics import grasp_size

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class TrainConfig:
    """Training settings; the defaults made the shipped model."""

    epochs: int = 200
    batch_size: int = 128
    learning_rate: float = 3e-3
    kl_weight: float = 1e-3
    holdout: float = 0.1
    seed: int = 0
    hidden: int = 64
    latent: int = 2
    #: Valid grasp-size range (m); None = where every grasp type has data (its
    #: ``coverage`` quantiles, intersected over types, rounded inward to a millimetre).
    size_range_m: tuple[float, float] | None = None
    coverage: float = 0.02

    def __post_init__(self) -> None:
        """Refuse settings that cannot train, before minutes are spent on them."""
        counts = {"epochs": self.epochs, "batch_size": self.batch_size,
                  "hidden": self.hidden, "latent": self.latent}
        for name, value in counts.items():
            if value < 1:
                raise ValueError(f"{name} must be at least 1, got {value}")
        if not (self.learning_rate > 0 and self.kl_weight >= 0):
            raise ValueError(f"learning_rate must be > 0 and kl_weight >= 0, got "
                             f"{self.learning_rate} and {self.kl_weight}")
        if not (0 < self.holdout < 1 and 0 <= self.coverage < 0.5):
            raise ValueError(f"holdout must be in (0, 1) and coverage in [0, 0.5), got "
                             f"{self.holdout} and {self.coverage}")
        if self.size_range_m is not None:
            lo, hi = self.size_range_m
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
                raise ValueError(f"size_range_m {lo}..{hi} must be 0 < low < high, metres")


@dataclass(frozen=True)
class TrainReport:
    """What the held-out rows say about the trained model."""

    epochs: int
    train_rows: int
    holdout_rows: int
    final_loss: float
    holdout_rms_rad: float  # reconstruction (posterior mean), all joints
    holdout_size_error_mean_mm: float  # decode(type, size, latent 0), measured by FK
    holdout_size_error_max_mm: float
    seconds: float

    def text(self) -> str:
        """The one-paragraph report ``synergy train`` prints."""
        return (
            f"trained {self.epochs} epochs on {self.train_rows} rows in {self.seconds:.1f} s; "
            f"held out {self.holdout_rows}: reconstruction RMS {self.holdout_rms_rad:.4f} rad, "
            f"grasp-size error mean {self.holdout_size_error_mean_mm:.2f} mm, "
            f"worst {self.holdout_size_error_max_mm:.2f} mm"
        )


@dataclass(frozen=True)
class TrainedDecoder:
    """The decoder's weights in original units: inputs [latent, one-hot, size m] -> rad."""

    w1: FloatArray  # (hidden, latent + K + 1)
    b1: FloatArray
    w2: FloatArray  # (7, hidden)
    b2: FloatArray
    grasp_types: tuple[str, ...]
    size_range_m: tuple[float, float]
    side: str
    data_sha256: str
    config: TrainConfig
    report: TrainReport

    def decode(self, latent: FloatArray, onehot: FloatArray, size_m: FloatArray) -> FloatArray:
        """The decoder in numpy (for checks; the runtime path is ONNX)."""
        return _forward((self.w1, self.b1, self.w2, self.b2), latent, onehot, size_m)


Weights = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


def _forward(w: Weights, latent: FloatArray, onehot: FloatArray, size_m: FloatArray) -> FloatArray:
    x = np.concatenate([latent, onehot, size_m[:, None]], axis=1)
    return np.asarray(np.maximum(x @ w[0].T + w[1], 0.0) @ w[2].T + w[3])


class _CVAE(nn.Module):
    def __init__(self, n_joints: int, n_cond: int, hidden: int, latent: int) -> None:
        super().__init__()
        self.latent = latent
        self.encoder = nn.Sequential(nn.Linear(n_joints + n_cond, hidden), nn.ReLU(),
                                     nn.Linear(hidden, 2 * latent))
        self.decoder = nn.Sequential(nn.Linear(latent + n_cond, hidden), nn.ReLU(),
                                     nn.Linear(hidden, n_joints))

    def encode(self, x: torch.Tensor, c: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        stats = self.encoder(torch.cat([x, c], dim=1))
        return stats[:, : self.latent], stats[:, self.latent :]

    def decode(self, z: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        out: torch.Tensor = self.decoder(torch.cat([z, c], dim=1))
        return out


#: How a progress bar is drawn: tqdm's (the ``progress`` extra) or the one-line text bar.
BarStyle = Literal["tqdm", "plain"]
#: What a command's ``--progress`` asks for: ``auto`` (a bar only on a terminal, tqdm's when
#: it is installed), a style whatever the stream, or ``none``.
PROGRESS_CHOICES = ("auto", "tqdm", "plain", "none")


def has_tqdm() -> bool:
    """Whether tqdm can be imported (``pip install 'rh8d-sdk[progress]'``)."""
    try:
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True


def choose_progress(choice: str, stream: TextIO) -> tuple[TextIO | None, BarStyle]:
    """The stream (None: no bar) and style a ``--progress`` choice gives on ``stream``.

    ``auto`` draws only when ``stream`` is a terminal (a log file or a pipe gets no redrawn
    line), with tqdm when it is installed; ``tqdm`` and ``plain`` draw whatever the stream;
    ``tqdm`` without tqdm is a ValueError that says what to install.
    """
    if choice == "none":
        return None, "plain"
    if choice == "plain":
        return stream, "plain"
    if choice == "tqdm":
        if not has_tqdm():
            raise ValueError("--progress tqdm needs tqdm: pip install 'rh8d-sdk[progress]'")
        return stream, "tqdm"
    if choice != "auto":
        raise ValueError(f"progress must be one of {', '.join(PROGRESS_CHOICES)}, got {choice!r}")
    if not stream.isatty():
        return None, "plain"
    return stream, "tqdm" if has_tqdm() else "plain"


class ProgressBar:
    """A progress bar redrawn in place on ``stream`` (None: nothing drawn): a one-line text
    bar (no dependency) or, with ``style="tqdm"``, tqdm's."""

    def __init__(self, total: int, stream: TextIO | None = None, width: int = 30, *,
                 style: BarStyle = "plain", unit: str = "epoch") -> None:
        self.total, self.width, self.stream = total, width, stream
        self._tqdm: Any = None
        if stream is not None and style == "tqdm":
            from tqdm import tqdm

            self._tqdm = tqdm(total=total, file=stream, unit=unit, dynamic_ncols=True)

    def update(self, done: int, note: str = "") -> None:
        """Redraw with ``done`` of ``total`` steps; ends the line at the last one."""
        if self.stream is None:
            return
        if self._tqdm is not None:
            self._tqdm.set_postfix_str(note, refresh=False)
            self._tqdm.update(done - self._tqdm.n)
            if done == self.total:
                self._tqdm.close()
            return
        filled = self.width * done // self.total
        bar = "#" * filled + "." * (self.width - filled)
        self.stream.write(f"\r[{bar}] {done}/{self.total} {note}")
        if done == self.total:
            self.stream.write("\n")
        self.stream.flush()

    def close(self) -> None:
        """End the bar early (an error, Ctrl-C): tqdm's line is finished, not left open."""
        if self._tqdm is not None:
            self._tqdm.close()


def size_range(data: GraspSet, coverage: float) -> tuple[float, float]:
    """The sizes every grasp type covers, rounded inward to whole millimetres."""
    lows, highs = [], []
    for k in range(len(data.grasp_types)):
        sizes = data.size_m[data.grasp_type == k]
        if sizes.size == 0:
            raise ValueError(f"no rows of grasp type {data.grasp_types[k]!r}")
        lows.append(np.quantile(sizes, coverage))
        highs.append(np.quantile(sizes, 1 - coverage))
    lo, hi = np.ceil(max(lows) * 1000) / 1000, np.floor(min(highs) * 1000) / 1000
    if not lo < hi:
        raise ValueError("the grasp types share no common range of sizes")
    return float(lo), float(hi)


def train(
    data: GraspSet, config: TrainConfig = TrainConfig(), progress: TextIO | None = sys.stderr,
    *, style: BarStyle = "plain",
) -> TrainedDecoder:
    """Train the cVAE on ``data`` and return its decoder in original units, with a report.

    ``progress``: where the epochs' bar goes (None: no bar), drawn in ``style``.
    """
    started = time.perf_counter()
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    bar = ProgressBar(config.epochs, progress, style=style)
    try:
        return _train(data, config, bar, started)
    finally:
        bar.close()
        torch.set_num_threads(threads)


def _train(
    data: GraspSet, config: TrainConfig, bar: ProgressBar, started: float
) -> TrainedDecoder:
    n, k = len(data), len(data.grasp_types)
    n_hold = round(n * config.holdout)
    if not 0 < n_hold < n:
        raise ValueError(f"holdout {config.holdout} leaves no training or no held-out rows")
    lo, hi = config.size_range_m or size_range(data, config.coverage)
    if lo < data.size_m.min() or hi > data.size_m.max():
        raise ValueError(
            f"size range {lo}..{hi} m reaches beyond the data's sizes "
            f"{data.size_m.min():.4f}..{data.size_m.max():.4f} m (sizes are metres)"
        )
    order = np.random.default_rng(config.seed).permutation(n)
    hold, fit = order[:n_hold], order[n_hold:]

    x_mean = data.postures[fit].mean(axis=0)
    x_std = np.maximum(data.postures[fit].std(axis=0), 1e-3)
    s_mean, s_std = float(data.size_m[fit].mean()), float(max(data.size_m[fit].std(), 1e-4))
    onehot = np.eye(k)[data.grasp_type]
    x = torch.tensor((data.postures - x_mean) / x_std, dtype=torch.float32)
    c = torch.tensor(np.concatenate([onehot, ((data.size_m - s_mean) / s_std)[:, None]], 1),
                     dtype=torch.float32)

    torch.manual_seed(config.seed)
    model = _CVAE(x.shape[1], c.shape[1], config.hidden, config.latent)
    optimiser = torch.optim.Adam(model.parameters(), lr=config.learning_rate)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, config.epochs)
    generator = torch.Generator().manual_seed(config.seed)
    fit_t = torch.tensor(fit)
    loss_value = float("nan")
    for epoch in range(config.epochs):
        model.train()
        total = 0.0
        shuffled = fit_t[torch.randperm(len(fit_t), generator=generator)]
        for start in range(0, len(fit), config.batch_size):
            batch = shuffled[start : start + config.batch_size]
            mu, logvar = model.encode(x[batch], c[batch])
            z = mu + torch.randn(mu.shape, generator=generator) * torch.exp(0.5 * logvar)
            recon = nn.functional.mse_loss(model.decode(z, c[batch]), x[batch])
            kl = -0.5 * torch.mean(torch.sum(1 + logvar - mu**2 - logvar.exp(), dim=1))
            loss = recon + config.kl_weight * kl
            optimiser.zero_grad()
            loss.backward()  # type: ignore[no-untyped-call]
            optimiser.step()
            total += loss.detach().item() * len(batch)
        schedule.step()
        loss_value = total / len(fit)
        bar.update(epoch + 1, f"loss {loss_value:.5f}")

    weights = _fold(model, x_mean, x_std, s_mean, s_std)
    model.eval()
    with torch.no_grad():
        mu, _ = model.encode(x[hold], c[hold])
        recon_rad = model.decode(mu, c[hold]).numpy() * x_std + x_mean
    rms = float(np.sqrt(np.mean((recon_rad - data.postures[hold]) ** 2)))
    inside = hold[(data.size_m[hold] >= lo) & (data.size_m[hold] <= hi)]
    q = _forward(weights, np.zeros((inside.size, config.latent)), onehot[inside],
                 data.size_m[inside])
    err = np.abs(grasp_size(full_q(clip_posture(q)), data.side) - data.size_m[inside]) * 1000
    report = TrainReport(config.epochs, fit.size, n_hold, loss_value, rms,
                         float(err.mean()) if err.size else float("nan"),
                         float(err.max()) if err.size else float("nan"),
                         time.perf_counter() - started)
    return TrainedDecoder(*weights, data.grasp_types, (lo, hi), data.side, data.sha256(),
                          config, report)


def _fold(
    model: _CVAE, x_mean: FloatArray, x_std: FloatArray, s_mean: float, s_std: float
) -> Weights:
    """The decoder's weights with the input and output standardisation folded in."""
    first, last = model.decoder[0], model.decoder[2]
    assert isinstance(first, nn.Linear) and isinstance(last, nn.Linear)
    w1 = first.weight.detach().double().numpy().copy()
    b1 = first.bias.detach().double().numpy().copy()
    b1 -= w1[:, -1] * s_mean / s_std
    w1[:, -1] /= s_std
    w2 = last.weight.detach().double().numpy() * x_std[:, None]
    b2 = last.bias.detach().double().numpy() * x_std + x_mean
    return w1, b1, w2, b2
