"""A learned policy as a controller plug-in: the weights ``tools/train_policy.py`` exported,
run with numba, without torch (issue 21).

Run it like any controller::

    odin-sim run station-keeping --controller examples/learned_policy.py:Policy
    odin-sim compare paper-constant --controller region_stsmc \\
        --controller examples/learned_policy.py:Policy

It computes what the environment ``odin_sim/StationKeeping-v0`` does with the policy's action:

1. the observation o (18) exactly as the environment builds it from the tick record
   (``odin_sim.envs.kernels.observation_into``, the same function, then the angles clipped to
   the observation box as the environment clips them): measured η (6) [m, rad], measured ν
   (6) [m/s, rad/s], Rᵀ(p_d − p) (3) [m], v_d (3) [m/s];
2. the network's input x_j = o[index_j] · scale_j (the file's ``observation_index`` and
   ``observation_scale``: the training wrapper's selection and scaling; the world position
   η[0:3] is not among them, so the policy does not depend on where the set point is);
3. the network: hidden layers h = act(W h + b) (``hidden_activation``: relu or tanh), then
   a = tanh(W h + b) ∈ [−1, 1]⁶ (SAC's squashed mean: the deterministic action);
4. the body wrench τ_i = a_i · τ_max,i [N, N m] (``wrench_limit``: the environment's
   ``envs.agent.wrench_limits`` of the thrusters it was trained with, stored in the file so
   that the policy is the same function of the state in every scenario), which the loop's
   allocation turns into thrusts as for every controller.

The policy acts once per ``period_s`` [s] (a gain; default: the agent period it was trained
at, in the file) and holds τ in between, as the environment holds its action over the physics
steps of one agent step; ``--set controllers.Policy.period_s=0.001`` makes it act every tick
of a 1 kHz scenario instead. The six diagnostics (the "sliding" slot) are the action a [-].

The weights file is ``examples/learned_policy.npz`` beside this module, or the file named by
the environment variable ``ODIN_SIM_POLICY_WEIGHTS``; :func:`make_policy` builds the
controller of any file. A missing file, a file that is not an ``.npz`` of this format, or
arrays of the wrong shape stop the command with one line naming the file and what was
expected (exit status 2).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import carray, njit

from odin_sim.control.interface import (
    KERNEL_BAD_PARAMETERS,
    KERNEL_BAD_STATE,
    KERNEL_OK,
    OUT_SIZE,
    OUT_SLIDING,
    OUT_TAU,
    TICK_DT,
    TICK_SIZE,
    Controller,
    ControllerContext,
    ControllerError,
    controller_kernel,
)
from odin_sim.envs.kernels import OBSERVATION_SIZE, observation_into

FORMAT_VERSION = 1
"""Version of the weights file's layout (the ``format_version`` array)."""
DEFAULT_WEIGHTS = Path(__file__).with_name("learned_policy.npz")
"""The committed weights (``tools/train_policy.py``'s export)."""
WEIGHTS_VARIABLE = "ODIN_SIM_POLICY_WEIGHTS"
"""Environment variable naming another weights file."""
ACTIVATIONS = ("relu", "tanh")
"""Hidden activations the kernel knows (their index is the code in the parameter vector)."""
ACTION_SIZE = 6
"""The action: the normalized body wrench a (6) [-]."""
MAX_LAYERS = 8
"""Most layers a file may have [-] (a sanity bound on the header)."""
STATE_SIZE = 7
"""Kernel state: ticks until the next evaluation [-], then the held τ (6) [N, N m]."""
HEADER = 3
"""Parameter vector header: number of layers L, activation code, period [s]; then L + 1
layer widths, the input index and scale (d₀ each), τ_max (6), and per layer W (row-major),
b."""


@dataclass(frozen=True)
class PolicyWeights:
    """A policy file's contents, validated.

    Attributes
    ----------
    path : the file it was read from
    observation_index : (d₀,) which observation entries the network reads [-]
    observation_scale : (d₀,) their scales [1/unit of each entry]
    wrench_limit : (6,) τ_max [N, N m]
    period_s : the agent period it was trained at [s]
    hidden_activation : "relu" or "tanh"
    reward_error : "region" or "point": the error it was trained to keep small
    weights : per layer W (d_{i+1}, d_i)
    biases : per layer b (d_{i+1},)
    training : what the trainer recorded (algorithm, seed, steps, ...), free-form
    """

    path: Path
    observation_index: np.ndarray
    observation_scale: np.ndarray
    wrench_limit: np.ndarray
    period_s: float
    hidden_activation: str
    reward_error: str
    weights: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]
    training: dict


def _bad(path: Path, expectation: str) -> ControllerError:
    return ControllerError(f"policy weights {path}: {expectation}")


def _array(path: Path, arrays: dict, key: str, ndim: int) -> np.ndarray:
    if key not in arrays:
        raise _bad(path, f"expected an array {key!r} (format {FORMAT_VERSION} of {__name__})")
    value = arrays[key]
    if value.ndim != ndim or value.dtype.kind not in "fiu":
        raise _bad(path, f"{key}: expected a {ndim}-D array of numbers, got shape {value.shape}")
    value = np.array(value, dtype=np.float64, order="C")  # keeps 0-D arrays 0-D
    if not np.all(np.isfinite(value)):
        raise _bad(path, f"{key}: expected finite numbers")
    return value


def load_weights(path: str | os.PathLike) -> PolicyWeights:
    """The validated contents of the weights file ``path`` (an ``.npz``).

    Parameters
    ----------
    path : str or os.PathLike
        The ``.npz`` that ``tools/train_policy.py`` writes (read without pickles).

    Returns
    -------
    PolicyWeights
        The arrays as float64 (the observation indices as int64), the training record.

    Raises
    ------
    ControllerError
        One line naming the file and what was expected: no such file, not an ``.npz`` of
        format :data:`FORMAT_VERSION`, a missing array, or an array of the wrong shape.
    """
    path = Path(path)
    if not path.is_file():
        raise _bad(path, "no such file (expected the .npz that tools/train_policy.py writes)")
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {key: npz[key] for key in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise _bad(path, f"expected an .npz file of numpy arrays ({type(exc).__name__})") from None
    version = _array(path, arrays, "format_version", 0)
    if version != FORMAT_VERSION:
        raise _bad(path, f"format_version: expected {FORMAT_VERSION}, got {version}")
    n_layers = int(_array(path, arrays, "n_layers", 0))
    if not 1 <= n_layers <= MAX_LAYERS:
        raise _bad(path, f"n_layers: expected 1 to {MAX_LAYERS}, got {n_layers}")
    activation = str(arrays.get("hidden_activation", np.array("")))
    if activation not in ACTIVATIONS:
        raise _bad(path, f"hidden_activation: expected one of {ACTIVATIONS}, got {activation!r}")
    reward_error = str(arrays.get("reward_error", np.array("")))
    if reward_error not in ("region", "point"):
        raise _bad(path, f"reward_error: expected 'region' or 'point', got {reward_error!r}")
    index = _array(path, arrays, "observation_index", 1)
    scale = _array(path, arrays, "observation_scale", 1)
    if index.shape != scale.shape or index.shape[0] == 0:
        raise _bad(
            path,
            f"observation_index and observation_scale: expected the same non-empty shape, got "
            f"{index.shape} and {scale.shape}",
        )
    if np.any(index != np.round(index)) or index.min() < 0 or index.max() >= OBSERVATION_SIZE:
        raise _bad(path, f"observation_index: expected integers in [0, {OBSERVATION_SIZE})")
    limit = _array(path, arrays, "wrench_limit", 1)
    if limit.shape != (ACTION_SIZE,) or np.any(limit <= 0.0):
        raise _bad(path, f"wrench_limit: expected 6 positive numbers [N, N m], got {limit}")
    period = float(_array(path, arrays, "period_s", 0))
    if not period > 0.0:
        raise _bad(path, f"period_s: expected a period > 0 [s], got {period}")
    weights, biases = [], []
    width = index.shape[0]
    for layer in range(n_layers):
        W = _array(path, arrays, f"layer{layer}_weight", 2)
        b = _array(path, arrays, f"layer{layer}_bias", 1)
        out = ACTION_SIZE if layer == n_layers - 1 else W.shape[0]
        if W.shape != (out, width) or b.shape != (out,):
            raise _bad(
                path,
                f"layer{layer}: expected weight ({out}, {width}) and bias ({out},), got "
                f"{W.shape} and {b.shape}",
            )
        weights.append(W)
        biases.append(b)
        width = out
    training = {}
    if "training" in arrays:
        try:
            training = json.loads(str(arrays["training"]))
        except json.JSONDecodeError:
            raise _bad(path, "training: expected a JSON string") from None
    return PolicyWeights(
        path=path,
        observation_index=index.astype(np.int64),
        observation_scale=scale,
        wrench_limit=limit,
        period_s=period,
        hidden_activation=activation,
        reward_error=reward_error,
        weights=tuple(weights),
        biases=tuple(biases),
        training=training,
    )


def parameter_vector(weights: PolicyWeights, period_s: float) -> np.ndarray:
    """The kernel's constant vector (layout: :data:`HEADER`) of ``weights`` acting every
    ``period_s`` [s].

    Parameters
    ----------
    weights : PolicyWeights
        The network.
    period_s : float
        How often it acts [s] (rounded to whole control periods by the kernel).

    Returns
    -------
    numpy.ndarray
        [n_layers, activation, period_s], the layer widths, the observation indices and
        scales, the wrench limit [N, N m], then each layer's W (row-major) and b.
    """
    widths = [weights.observation_index.shape[0]] + [W.shape[0] for W in weights.weights]
    parts = [
        np.array(
            [len(weights.weights), ACTIVATIONS.index(weights.hidden_activation), period_s],
            dtype=np.float64,
        ),
        np.array(widths, dtype=np.float64),
        weights.observation_index.astype(np.float64),
        weights.observation_scale,
        weights.wrench_limit,
    ]
    for W, b in zip(weights.weights, weights.biases, strict=True):
        parts += [W.ravel(), b]
    return np.concatenate(parts)


def policy_action(weights: PolicyWeights, observation: np.ndarray) -> np.ndarray:
    """The deterministic action a (6,) ∈ [−1, 1] for an observation (18,) (numpy reference of
    what the kernel computes; the trainer exports the network this function evaluates).

    Parameters
    ----------
    weights : PolicyWeights
        The network.
    observation : numpy.ndarray
        (18,) the environment's observation (``odin_sim.envs.env``: m, rad, m/s, rad/s).

    Returns
    -------
    numpy.ndarray
        (6,) the normalized wrench a [-]; τ = a · ``wrench_limit`` [N, N m].
    """
    h = np.asarray(observation, dtype=np.float64)[weights.observation_index]
    h = h * weights.observation_scale
    last = len(weights.weights) - 1
    for layer, (W, b) in enumerate(zip(weights.weights, weights.biases, strict=True)):
        h = W @ h + b
        if layer < last:
            h = np.maximum(h, 0.0) if weights.hidden_activation == "relu" else np.tanh(h)
    return np.tanh(h)


@njit(cache=True)
def _expected_length(parameters: np.ndarray) -> int:
    """Length the header describes, or −1 if the header itself is malformed."""
    if parameters.shape[0] < HEADER:
        return -1
    n_layers = int(parameters[0])
    if n_layers < 1 or n_layers > MAX_LAYERS or parameters.shape[0] < HEADER + n_layers + 1:
        return -1
    inputs = int(parameters[HEADER])
    if int(parameters[HEADER + n_layers]) != ACTION_SIZE or inputs < 1:
        return -1
    length = HEADER + n_layers + 1 + 2 * inputs + ACTION_SIZE
    for layer in range(n_layers):
        rows = int(parameters[HEADER + layer + 1])
        cols = int(parameters[HEADER + layer])
        if rows < 1:
            return -1
        length += rows * cols + rows
    return length


@njit(cache=True)
def env_observation(tick: np.ndarray, observation: np.ndarray) -> None:
    """The environment's observation (18) of a tick record: ``observation_into``, then what
    ``OdinEnv._observation`` does to it on a step that is not unstable (the angles clipped to
    the box; NaN passes, as through ``np.clip``; after an unstable step the episode ends, so
    no action is taken on the environment's scrubbed observation).

    Parameters
    ----------
    tick : numpy.ndarray
        (TICK_SIZE,) the tick record (``control.interface``).
    observation : numpy.ndarray
        (18,) receives the observation [m, rad, m/s, rad/s].
    """
    observation_into(tick, np.empty((3, 3)), observation)
    for i in range(3):
        bound = math.pi / 2 if i == 1 else math.pi
        if observation[3 + i] < -bound:
            observation[3 + i] = -bound
        elif observation[3 + i] > bound:
            observation[3 + i] = bound


@njit(cache=True)
def policy_tick(
    parameters: np.ndarray, state: np.ndarray, tick: np.ndarray, out: np.ndarray
) -> int:
    """τ (6) [N, N m] into ``out`` (held between evaluations); the action a into the sliding
    slot. Returns ``KERNEL_BAD_PARAMETERS`` if the vector is not the header's length.

    Parameters
    ----------
    parameters : numpy.ndarray
        :func:`parameter_vector`.
    state : numpy.ndarray
        (STATE_SIZE,) ticks left until the next evaluation, then the held τ [N, N m].
    tick : numpy.ndarray
        (TICK_SIZE,) the tick record: dt [s] and the measured state are read.
    out : numpy.ndarray
        (OUT_SIZE,) receives τ [N, N m] and, at an evaluation, a [-] in the sliding slot.

    Returns
    -------
    int
        ``KERNEL_OK``, ``KERNEL_BAD_PARAMETERS`` or ``KERNEL_BAD_STATE``.
    """
    if _expected_length(parameters) != parameters.shape[0]:
        return KERNEL_BAD_PARAMETERS
    if state.shape[0] != STATE_SIZE:
        return KERNEL_BAD_STATE
    if state[0] <= 0.0:
        n_layers = int(parameters[0])
        relu = int(parameters[1]) == 0
        hold = max(1.0, math.floor(parameters[2] / tick[TICK_DT] + 0.5))
        widths = parameters[HEADER : HEADER + n_layers + 1]
        inputs = int(widths[0])
        widest = inputs
        for layer in range(n_layers + 1):
            widest = max(widest, int(widths[layer]))
        offset = HEADER + n_layers + 1
        observation = np.empty(OBSERVATION_SIZE)
        env_observation(tick, observation)
        h = np.zeros(widest)
        nxt = np.zeros(widest)
        for j in range(inputs):
            h[j] = observation[int(parameters[offset + j])] * parameters[offset + inputs + j]
        offset += 2 * inputs
        limit = parameters[offset : offset + ACTION_SIZE]
        offset += ACTION_SIZE
        for layer in range(n_layers):
            cols = int(widths[layer])
            rows = int(widths[layer + 1])
            bias = offset + rows * cols
            for r in range(rows):
                total = 0.0
                for c in range(cols):
                    total += parameters[offset + r * cols + c] * h[c]
                total += parameters[bias + r]
                if layer == n_layers - 1:
                    nxt[r] = math.tanh(total)
                elif relu:
                    nxt[r] = max(total, 0.0)
                else:
                    nxt[r] = math.tanh(total)
            offset = bias + rows
            for r in range(rows):
                h[r] = nxt[r]
        for i in range(ACTION_SIZE):
            state[1 + i] = h[i] * limit[i]
            out[OUT_SLIDING + i] = h[i]
        state[0] = hold
    for i in range(ACTION_SIZE):
        out[OUT_TAU + i] = state[1 + i]
    state[0] -= 1.0
    return KERNEL_OK


@controller_kernel
def policy_kernel(parameters, n_parameters, state, n_state, tick, out):
    """The compiled kernel of :func:`policy_tick` (C signature of ``control.interface``).

    Parameters
    ----------
    parameters, state, tick, out : float64 pointer
        The C arrays: the network's vector; the hold counter and τ; the tick record; τ, a.
    n_parameters, n_state : int64
        Their lengths (of ``parameters`` and ``state``).

    Returns
    -------
    int64
        :func:`policy_tick`'s status.
    """
    return policy_tick(
        carray(parameters, (n_parameters,)),
        carray(state, (n_state,)),
        carray(tick, (TICK_SIZE,)),
        carray(out, (OUT_SIZE,)),
    )


def make_policy(weights: PolicyWeights, name: str = "Policy") -> Controller:
    """The controller of ``weights`` (:func:`load_weights`).

    Its one gain, ``period_s`` [s], defaults to the period the file was trained at. It tracks
    the region (the metrics measure the error beyond it) when it was trained on the error
    beyond the region (the file's ``reward_error``).

    Parameters
    ----------
    weights : PolicyWeights
        The network.
    name : str
        The controller's name.

    Returns
    -------
    Controller
        A compiled controller whose gains are ``period_s`` [s].
    """

    def check(gains: object) -> None:
        if not (isinstance(gains.period_s, int | float) and gains.period_s > 0.0):
            raise ValueError(f"{name}.period_s: expected a period > 0 [s], got {gains.period_s}")

    gains = dataclasses.make_dataclass(
        "PolicyGains",
        [("period_s", float, dataclasses.field(default=weights.period_s))],
        frozen=True,
        namespace={
            "__post_init__": check,
            "__doc__": f"period_s: how often the policy acts [s] (trained at {weights.period_s})",
        },
    )

    def parameters(gains: object, context: ControllerContext) -> np.ndarray:
        del context
        return parameter_vector(weights, float(gains.period_s))

    return Controller(
        name=name,
        description=f"learned policy, weights {weights.path.name} (examples/learned_policy.py)",
        gains=gains,
        state_size=STATE_SIZE,
        kernel=policy_kernel,
        tick=policy_tick,
        parameters=parameters,
        tracks_region=weights.reward_error == "region",
    )


def __getattr__(name: str) -> object:
    """``Policy`` and ``WEIGHTS``, built from the weights file when first asked for (PEP 562),
    so that importing the module's functions (``tools/train_policy.py`` does, to write a file
    of this format) does not need the file."""
    if name == "WEIGHTS":
        globals()["WEIGHTS"] = load_weights(os.environ.get(WEIGHTS_VARIABLE) or DEFAULT_WEIGHTS)
        return globals()["WEIGHTS"]
    if name == "Policy":
        globals()["Policy"] = make_policy(__getattr__("WEIGHTS"))
        return globals()["Policy"]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
