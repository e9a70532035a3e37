"""Neural-network ocean-current model of eq. 20, trained by Bayesian-regularized LM (trainbr)."""
from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable

import numpy as np

from pdf_planner.core.ocean.field import OceanField, points_and_times, sample_grid
from pdf_planner.core.scenario import Roi, Scenario, ScenarioError
from pdf_planner.core.scenario.settings import CurrentSettings

ARRAYS = ('w1', 'b1', 'w2', 'b2', 'input_min', 'input_max', 'target_min', 'target_max')


def _sigmoid(n: np.ndarray) -> np.ndarray:
    """Logistic sigma(n) = 1 / (1 + exp(-n)) of eq. 20."""
    return 0.5 * (1.0 + np.tanh(0.5 * n))


def _span(low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """high - low, with 1 for constant columns so that mapminmax stays finite."""
    span = np.asarray(high, dtype=float) - np.asarray(low, dtype=float)
    return np.where(span > 0.0, span, 1.0)


class CurrentModel:
    """v(x, y, t) = W2 sigma(W1 [x y t]^T + b1) + b2 (eq. 20), inputs and outputs in [-1, 1].

    The weights act on min-max normalized inputs and produce normalized outputs (MATLAB's
    mapminmax); predict() applies the equivalent physical-unit weights.
    """

    def __init__(self, *, w1: np.ndarray, b1: np.ndarray, w2: np.ndarray, b2: np.ndarray,
                 input_min: np.ndarray, input_max: np.ndarray, target_min: np.ndarray,
                 target_max: np.ndarray, metadata: dict[str, Any] | None = None) -> None:
        self.w1, self.b1, self.w2, self.b2 = (np.array(a, dtype=float) for a in (w1, b1, w2, b2))
        self.input_min, self.input_max, self.target_min, self.target_max = (
            np.array(a, dtype=float) for a in (input_min, input_max, target_min, target_max))
        s = len(self.b1)
        shapes = {'w1': (s, 3), 'b1': (s,), 'w2': (2, s), 'b2': (2,), 'input_min': (3,),
                  'input_max': (3,), 'target_min': (2,), 'target_max': (2,)}
        for name, shape in shapes.items():
            value = getattr(self, name)
            if value.shape != shape or not np.all(np.isfinite(value)):
                raise ValueError(f'{name}: expected finite shape {shape}, got {value.shape}')
        self.metadata = dict(metadata or {})
        in_scale = 2.0 / _span(self.input_min, self.input_max)
        out_half = 0.5 * _span(self.target_min, self.target_max)
        self._w1_raw = self.w1 * in_scale
        self._b1_raw = self.b1 - self._w1_raw @ self.input_min - self.w1.sum(axis=1)
        self._w2_raw_t = (self.w2 * out_half[:, None]).T
        self._b2_raw = (self.b2 + 1.0) * out_half + self.target_min

    @property
    def hidden_units(self) -> int:
        """s, the number of sigmoids in the hidden layer."""
        return len(self.b1)

    @property
    def parameter_count(self) -> int:
        """P = 6 s + 2 weights and biases."""
        return 6 * self.hidden_units + 2

    @property
    def time_span_s(self) -> tuple[float, float]:
        """Earliest and latest time [s] of the training data."""
        return float(self.input_min[2]), float(self.input_max[2])

    @property
    def model_id(self) -> str:
        """Content hash of the weights and normalization (16 hex digits)."""
        digest = hashlib.sha256()
        for name in ARRAYS:
            digest.update(np.ascontiguousarray(getattr(self, name), dtype='<f8').tobytes())
        return digest.hexdigest()[:16]

    def predict(self, points: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        """Current [m/s] (N, 2) of eq. 20 at points (N, 2) [m] and times t [s], scalar or (N,)."""
        points, times = points_and_times(points, t)
        net = points @ self._w1_raw[:, :2].T + self._b1_raw
        net += np.multiply.outer(times, self._w1_raw[:, 2]) if times.ndim else (
            float(times) * self._w1_raw[:, 2])
        return _sigmoid(net) @ self._w2_raw_t + self._b2_raw

    def save(self, path: str | Path) -> Path:
        """Write the weights, normalization and metadata (JSON) to an .npz file."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {name: getattr(self, name) for name in ARRAYS}
        with path.open('wb') as stream:
            np.savez(stream, metadata=np.array(json.dumps(self.metadata, sort_keys=True)),
                     **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> CurrentModel:
        """Read a model written by save(); ValueError if the file is not one."""
        try:
            with np.load(Path(path), allow_pickle=False) as data:
                arrays = {name: data[name] for name in ARRAYS}
                metadata = json.loads(str(data['metadata']))
        except (OSError, KeyError, ValueError) as error:
            raise ValueError(f'{path}: not a current model ({error})') from None
        return cls(metadata=metadata, **arrays)


@dataclass(frozen=True)
class TrainingReport:
    """Outcome of trainbr: the Bayesian hyperparameters and the fit (Foresee & Hagan 1997)."""

    epochs: int
    stop_reason: str
    alpha: float                 # weight-decay hyperparameter of F = beta E_D + alpha E_W
    beta: float                  # data hyperparameter
    gamma: float                 # effective number of parameters
    parameter_count: int         # P
    residual_count: int          # N, two per sample
    mu: float                    # final Levenberg-Marquardt damping
    sse_normalized: float        # E_D, sum of squared normalized errors
    ssw: float                   # E_W, sum of squared weights
    training_rmse_mps: float     # RMS vector error on the training samples [m/s]
    seconds: float               # wall-clock training time


@dataclass(frozen=True)
class TrainbrOptions:
    """trainbr's defaults (MATLAB): mu 0.005, x0.1 on success, x10 on failure, up to 1e10."""

    max_epochs: int = 1000
    mu: float = 0.005
    mu_dec: float = 0.1
    mu_inc: float = 10.0
    mu_max: float = 1e10
    min_grad: float = 1e-7


class _Network:
    """The normalized one-hidden-layer network and its analytic Jacobian, for training."""

    def __init__(self, inputs: np.ndarray, hidden_units: int) -> None:
        s = hidden_units
        self.inputs = inputs          # (N, 3) in [-1, 1]
        self.s = s
        self._inputs_1 = np.column_stack([inputs, np.ones(len(inputs))])
        # Parameter index of (j, i): W1[j, i] for i < 3, b1[j] for i = 3; then the output
        # layer's [W2[k, :], b2[k]] for k = 0, 1.
        j, i = np.meshgrid(np.arange(s), np.arange(4), indexing='ij')
        self._hidden_columns = np.where(i < 3, 3 * j + i, 3 * s + j).ravel()
        self._own_columns = [np.append(np.arange((4 + k) * s, (5 + k) * s), 6 * s + k)
                             for k in range(2)]

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """Split the parameter vector [W1 (row-major), b1, W2 (row-major), b2]."""
        s = self.s
        return (x[:3 * s].reshape(s, 3), x[3 * s:4 * s], x[4 * s:6 * s].reshape(2, s), x[6 * s:])

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Hidden activations (N, s) and outputs (N, 2)."""
        w1, b1, w2, b2 = self.unpack(x)
        hidden = _sigmoid(self.inputs @ w1.T + b1)
        return hidden, hidden @ w2.T + b2

    def gauss_newton(self, x: np.ndarray, hidden: np.ndarray,
                     err: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """J'J (P, P) and J'e (P,) for J = d outputs / d parameters, without forming J.

        err stacks output 0 of every sample, then output 1. With x~ = [x 1] and
        Q[n, (j, i)] = sigma'(n_j) x~_i, the hidden-layer columns of output k are
        Q[n, (j, i)] W2[k, j], so their block of J'J is (Q'Q) * (W2'W2 per j, j'); the output
        layer's columns are H = [sigma(n) 1], shared by both outputs at different places.
        """
        s, count = self.s, len(self.inputs)
        _, _, w2, _ = self.unpack(x)
        slope = hidden * (1.0 - hidden)                          # sigma' = sigma (1 - sigma)
        q = (slope[:, :, None] * self._inputs_1[:, None, :]).reshape(count, 4 * s)
        own = np.column_stack([hidden, np.ones(count)])          # H, (N, s + 1)
        errors = err.reshape(2, count).T                         # (N, 2)
        qq, qh, hh = q.T @ q, q.T @ own, own.T @ own
        w2_rep = np.repeat(w2, 4, axis=1)                        # W2[k, j] for every (j, i)
        jtj = np.zeros((6 * s + 2, 6 * s + 2))
        jte = np.zeros(6 * s + 2)
        hidden_cols = self._hidden_columns
        jtj[np.ix_(hidden_cols, hidden_cols)] = qq * (w2_rep.T @ w2_rep)
        jte[hidden_cols] = ((q.T @ errors) * w2_rep.T).sum(axis=1)
        own_errors = own.T @ errors
        for k in range(2):
            own_cols = self._own_columns[k]
            cross = qh * w2_rep[k][:, None]
            jtj[np.ix_(hidden_cols, own_cols)] = cross
            jtj[np.ix_(own_cols, hidden_cols)] = cross.T
            jtj[np.ix_(own_cols, own_cols)] = hh
            jte[own_cols] = own_errors[:, k]
        return jtj, jte


def _nguyen_widrow(hidden_units: int, rng: np.random.Generator) -> np.ndarray:
    """Initial parameters: Nguyen-Widrow hidden layer (logistic active range), small outputs."""
    s = hidden_units
    magnitude = 2.0 * 0.7 * s ** (1.0 / 3.0)      # x2: logsig's active range is twice tansig's
    w1 = rng.uniform(-1.0, 1.0, size=(s, 3))
    w1 *= magnitude / np.linalg.norm(w1, axis=1, keepdims=True)
    b1 = magnitude * np.linspace(-1.0, 1.0, s) * np.sign(w1[:, 0])
    w2 = rng.uniform(-0.5, 0.5, size=(2, s))
    b2 = rng.uniform(-0.5, 0.5, size=2)
    return np.concatenate([w1.ravel(), b1, w2.ravel(), b2])


def train_trainbr(inputs: np.ndarray, targets: np.ndarray, *, hidden_units: int,
                  options: TrainbrOptions | None = None, seed: int = 0, data_source: str = '',
                  progress: Callable[[int, TrainingReport], None] | None = None
                  ) -> tuple[CurrentModel, TrainingReport]:
    """Fit eq. 20 to samples by Levenberg-Marquardt with Bayesian regularization (trainbr).

    Minimizes F = beta E_D + alpha E_W over the normalized weights. After every accepted LM step
    the hyperparameters are re-estimated (MacKay; Foresee & Hagan 1997):
    gamma = P - alpha tr[(beta J'J + alpha I)^-1], alpha = gamma / (2 E_W),
    beta = (N - gamma) / (2 E_D).

    Args:
        inputs: (N, 3) samples [x m, y m, t s].
        targets: (N, 2) currents [u, v] m/s at those samples.
        hidden_units: s, the number of hidden sigmoids.
        options: LM/trainbr settings (MATLAB defaults).
        seed: seed of the initial weights.
        data_source: recorded in the model metadata.
        progress: called after every epoch with the epoch number and the running report.
    """
    options = options or TrainbrOptions()
    inputs = np.asarray(inputs, dtype=float)
    targets = np.asarray(targets, dtype=float)
    if inputs.ndim != 2 or inputs.shape[1] != 3:
        raise ValueError(f'inputs: expected shape (N, 3), got {inputs.shape}')
    if targets.shape != (len(inputs), 2):
        raise ValueError(f'targets: expected shape ({len(inputs)}, 2), got {targets.shape}')
    if not (np.all(np.isfinite(inputs)) and np.all(np.isfinite(targets))):
        raise ValueError('inputs, targets: contain NaN or inf')
    if hidden_units < 1:
        raise ValueError(f'hidden_units: must be >= 1, got {hidden_units}')
    started = time.perf_counter()
    input_min, input_max = inputs.min(axis=0), inputs.max(axis=0)
    target_min, target_max = targets.min(axis=0), targets.max(axis=0)
    net = _Network(2.0 * (inputs - input_min) / _span(input_min, input_max) - 1.0, hidden_units)
    goal = (2.0 * (targets - target_min) / _span(target_min, target_max) - 1.0).T.ravel()
    x = _nguyen_widrow(hidden_units, np.random.default_rng(seed))
    count, residuals = len(x), goal.size

    def errors(params: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        hidden, outputs = net.forward(params)
        return hidden, goal - outputs.T.ravel()

    hidden, err = errors(x)
    sse, ssw = float(err @ err), float(x @ x)
    gamma = float(count)
    beta = 1.0 if sse == 0.0 else (residuals - gamma) / (2.0 * sse)
    alpha = gamma / (2.0 * ssw)
    mu = options.mu
    epoch, stop = 0, 'max_epochs'

    def report() -> TrainingReport:
        out_half = 0.5 * _span(target_min, target_max)
        scaled = err.reshape(2, -1) * out_half[:, None]
        rmse = math.sqrt(float((scaled * scaled).sum()) / len(inputs))
        return TrainingReport(
            epochs=epoch, stop_reason=stop, alpha=alpha, beta=beta, gamma=gamma,
            parameter_count=count, residual_count=residuals, mu=mu, sse_normalized=sse, ssw=ssw,
            training_rmse_mps=rmse, seconds=time.perf_counter() - started)

    while epoch < options.max_epochs:
        jtj, jte = net.gauss_newton(x, hidden, err)
        eigenvalues, eigenvectors = np.linalg.eigh(jtj)
        eigenvalues = np.maximum(eigenvalues, 0.0)
        rhs = eigenvectors.T @ (beta * jte - alpha * x)     # -grad F / 2, in J'J's eigenbasis
        if 2.0 * float(np.linalg.norm(rhs)) < options.min_grad:
            stop = 'min_grad'
            break
        performance = beta * sse + alpha * ssw
        while mu <= options.mu_max:
            trial = x + eigenvectors @ (rhs / (beta * eigenvalues + alpha + mu))
            trial_hidden, trial_err = errors(trial)
            trial_sse, trial_ssw = float(trial_err @ trial_err), float(trial @ trial)
            if beta * trial_sse + alpha * trial_ssw < performance:
                x, hidden, err, sse, ssw = trial, trial_hidden, trial_err, trial_sse, trial_ssw
                mu = max(mu * options.mu_dec, 1e-20)
                break
            mu *= options.mu_inc
        if mu > options.mu_max:
            stop = 'max_mu'
            break
        epoch += 1
        gamma = count - alpha * float(np.sum(1.0 / (beta * eigenvalues + alpha)))
        beta = 1.0 if sse == 0.0 else (residuals - gamma) / (2.0 * sse)
        alpha = gamma / (2.0 * ssw)
        if progress is not None:
            progress(epoch, report())
    final = report()
    w1, b1, w2, b2 = net.unpack(x)
    metadata = {
        'data_source': data_source,
        'trained_at': datetime.now(timezone.utc).isoformat(timespec='seconds'),
        'training': asdict(final),
        'sample_count': len(inputs),
    }
    model = CurrentModel(w1=w1, b1=b1, w2=w2, b2=b2, input_min=input_min, input_max=input_max,
                         target_min=target_min, target_max=target_max, metadata=metadata)
    return model, final


CACHE_FORMAT = 1   # bump when training changes, so cached models are not reused


def training_set(scenario: Scenario, ocean: OceanField,
                 settings: CurrentSettings) -> tuple[np.ndarray, np.ndarray]:
    """The forecast eq. 20 is trained on: the ocean on the training grid every interval.

    Times run over [t_0, t_f], clipped to the data's time span when the ocean has one.
    """
    start, end = scenario.time.start_s, scenario.time.end_s
    span = getattr(ocean, 'time_span_s', None)
    if span is not None:
        start, end = max(start, span[0]), min(end, span[1])
        if end < start:
            raise ScenarioError(
                f'current: the data ({span[0]:g} to {span[1]:g} s) miss the mission time '
                f'[{scenario.time.start_s:g}, {scenario.time.end_s:g}] s')
    times = np.arange(start, end + 1e-9, settings.training_interval_s)
    return sample_grid(ocean, length_x_m=scenario.roi.length_x_m,
                       length_y_m=scenario.roi.length_y_m, grid=settings.training_grid,
                       times_s=times)


def training_cache_key(scenario: Scenario) -> str:
    """Hash of everything the trained model depends on (16 hex digits), to key a model cache:
    for HF radar, every file of the set with its size and modification time."""
    current = scenario.settings.current
    data_files = None
    if current.source == 'hfradar' and current.hfradar.path:
        from pdf_planner.core.ocean.hfradar import resolve_sources
        base_dir = None if scenario.source_path is None else scenario.source_path.parent
        try:
            sources = resolve_sources(current.hfradar.path, base_dir)
        except ValueError as error:
            sources = [str(error)]
        data_files = []
        for source in sources:
            path = Path(source)
            stat = path.stat() if '://' not in source and path.is_file() else None
            data_files.append([str(path.resolve()), stat.st_size, stat.st_mtime_ns]
                              if stat else source)
    settings = scenario.settings
    key = {'format': CACHE_FORMAT, 'seed': settings.seed, 'current': asdict(settings.current),
           'roi': asdict(settings.roi), 'time': asdict(settings.time), 'data_file': data_files}
    text = json.dumps(key, sort_keys=True, default=str)
    return hashlib.sha256(text.encode('utf-8')).hexdigest()[:16]


def query_refusal(points: np.ndarray, times: np.ndarray, *, roi: Roi, model: CurrentModel,
                  settings: CurrentSettings) -> str:
    """Why a batched query should be refused ('' if it is fine): NaN, far outside W or the data."""
    if not (np.all(np.isfinite(points)) and np.all(np.isfinite(times))):
        return 'x, y, t: contain NaN or inf'
    margin = settings.query_margin_m
    outside = ((points[:, 0] < -margin) | (points[:, 0] > roi.length_x_m + margin)
               | (points[:, 1] < -margin) | (points[:, 1] > roi.length_y_m + margin))
    if outside.any():
        index = int(np.flatnonzero(outside)[0])
        return (f'x, y: point {index} ({points[index, 0]:g}, {points[index, 1]:g}) m is more than '
                f'{margin:g} m outside W = [0, {roi.length_x_m:g}] x [0, {roi.length_y_m:g}] m')
    low, high = model.time_span_s
    late = (times < low - settings.query_margin_s) | (times > high + settings.query_margin_s)
    if late.any():
        index = int(np.flatnonzero(late)[0])
        return (f't: time {index} ({times[index]:g} s) is more than {settings.query_margin_s:g} s '
                f'outside the model data [{low:g}, {high:g}] s')
    return ''
