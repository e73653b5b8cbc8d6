"""Feed-forward ReLU networks for the task->meta map, grid-searched all at once.

The paper (Sec. 3.2.2, 4.4.3, 5.3) learns the map with ReLU networks trained on the mean
absolute error with Adam (batch 32, at most 1000 epochs, early stop after 10 epochs without
validation gain on a random 20 % split) and picks hidden layers x neurons x learning rate by
a grid search on the validation MAE. :class:`DNNEstimator` does that, but trains every grid
member *side by side* instead of one after the other.

How the grid is stacked
-----------------------
One :class:`_Stack` per distinct width in the grid (widths below 16 padded to a multiple of 4,
see :func:`_stack_width`). Inside a stack the members are sorted deepest first; hidden layer
``l`` is one ``torch.bmm`` over the first ``n_l`` members (those deeper than ``l``), and each
member goes to the output layer right after its own last hidden layer. So no depth is padded
and no layer is an identity stand-in: every member computes exactly its own network (padded
neurons stay exactly zero), with its own learning rate (a per-element lr buffer) and its own
early stopping. A stopped member is dropped from its stack (the survivors' weights, Adam
moments and best weights are carried over by one ``index_select`` per layer), so steps get
cheaper as the grid converges.

All stacks train in lockstep (:class:`_Grid`): an epoch's shuffled rows are gathered once,
the L1 loss gradient is three operations over every member's outputs, and one multi-tensor
fused Adam call steps every stack; the whole epoch is one flat list of bound calls. The
forward and backward passes are written out (an MLP with ReLU and an L1 loss has a short
closed-form gradient) into preallocated buffers; biases ride along as a trailing column of
ones, so each layer costs one matmul forward and two backward. Training runs under
``torch.inference_mode`` (no autograd bookkeeping, ~30 % less per operation than no_grad).
Why not autograd + ``torch.optim`` or ``torch.func.vmap`` over ``functional_call``: at these
sizes (batch 32, width <= 64, one CPU thread) a narrow stack's step is bound by the *number*
of tensor operations, ~2-4 us each, and a wide one's by memory traffic, not by arithmetic.
The hand-written step is ~5 operations per layer per stack; autograd adds graph construction
and its own backward operations, vmap adds batching-rule dispatch on top, and a per-parameter
optimiser adds work per tensor.

Measured with ``benchmarks/bench_grid_search.py --rounds 3`` (48 networks, 500 tuples, one
thread, a shared two-core AMD EPYC): see docs/performance.md. What is left (``--profile``, an
epoch of the whole grid at its start) is the matrix products themselves (~70 % of the time,
only 1.1-1.3x slower in place than the same calls hot in cache: bound by the kernels, not by
memory), ReLU (~15 %) and Adam (~13 %). Per width, an epoch does its product arithmetic at
~6 % (10 neurons), ~18 % (20), 20-31 % (32) and ~45 % (64) of this core's large-GEMM rate: the
narrow stacks, whose members train longest (~450 epochs for the slowest one), are bound by
the cost per small product, not by arithmetic.

Every member draws its initial weights from its own ``torch.Generator`` seeded from
``(random_state, depth, width)``; the validation split and the mini-batch order come from a
generator seeded with ``random_state`` alone and are the same for every member. A grid of one
therefore trains the same network as the same configuration inside the full grid, up to the
rounding of batched matmuls of another batch count (a test checks 1e-10 agreement in float64).

Prediction needs no torch: the selected network is kept as NumPy arrays and evaluated with a
handful of matmuls (about 10-30 us for one query).
"""

from __future__ import annotations

import itertools
import json
import math
import numbers
import time
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from typing import Any, Iterator, Sequence

import numpy as np
import torch
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils import check_random_state
from sklearn.exceptions import NotFittedError
from sklearn.utils.validation import validate_data

from .._json import to_jsonable
from .._validation import ModelFields, model_array, refuse_casts
from ..errors import ModelFileError, ValidationError
from ._base import MapEstimatorMixin, column_scale

__all__ = ["DNNEstimator"]

# Adam constants (Kingma & Ba defaults, as in torch.optim.Adam)
_BETA1 = 0.9
_BETA2 = 0.999
_EPS = 1e-8

_DTYPES = {"float32": torch.float32, "float64": torch.float64}

#: most hidden layers, neurons per layer and grid members (sizes checked before training)
MAX_HIDDEN_LAYERS: int = 100
MAX_NEURONS: int = 4096
MAX_GRID_MEMBERS: int = 10_000
#: largest |input| a prediction accepts: standardising and a few layers stay finite below it
MAX_INPUT_ABS: float = 1e100
# largest |weight|, |mean| or scale a loaded network may hold (training gives O(1)-O(1e3))
_MAX_WEIGHT = 1e12

# threshold_backward(grad, x, 0) is ReLU's backward (grad where x > 0, else 0) in one kernel
# writing into a preallocated buffer; torch.where / a boolean multiply are several times slower.
# The overload's raw ``_op`` skips the dispatcher's Python wrapper (~40 % of the call); it is
# private, so a torch without it gets the public overload, which computes the same.
_relu_backward = getattr(torch.ops.aten.threshold_backward.grad_input, "_op",
                         torch.ops.aten.threshold_backward.grad_input)

# Adam in one pass over memory (the kernel behind torch.optim.Adam(fused=True)); the unfused
# fallback below does the same arithmetic in eight passes, which is ~3x slower at our sizes
_fused_adam = getattr(torch, "_fused_adam_", None)


# ----------------------------------------------------------------------------------------------
# seeds, data order and initial weights (module level so a test can rebuild one member alone)
# ----------------------------------------------------------------------------------------------
def _member_seed(base_seed: int, depth: int, width: int) -> int:
    """Seed of a member's initial weights: a function of the architecture, not of grid position."""
    # SeedSequence only mixes the integers into a well-spread seed; the draws are torch's. The
    # shift is on a Python int: numpy < 2 promotes uint64 >> int to float64 and refuses it
    return int(np.random.SeedSequence([base_seed, depth, width]).generate_state(1, np.uint64)[0]) >> 1


def _init_member(n_in: int, n_out: int, depth: int, width: int, seed: int) -> list[torch.Tensor]:
    """Initial weights of one network, each layer as an augmented matrix (last row = bias).

    Glorot-uniform weights, U(-b, b) with b = sqrt(6 / (fan_in + fan_out)), and zero biases:
    Keras's default, so most likely the paper's. (He-uniform, the usual ReLU choice, was tried:
    on the benchmark its selected network had a 1.6x larger validation MAE.) Drawn in float64
    so that float32 and float64 fits start from the same point up to rounding.

    Returns
    -------
    list of Tensor
        ``depth`` hidden matrices of shape (fan_in + 1, width), then the output matrix of
        shape (width + 1, n_out).
    """
    gen = torch.Generator().manual_seed(seed)
    mats = []
    fans = [n_in] + [width] * depth
    for layer in range(depth + 1):
        fan_in = fans[layer]
        fan_out = width if layer < depth else n_out
        bound = math.sqrt(6.0 / (fan_in + fan_out))
        w = (torch.rand(fan_in, fan_out, generator=gen, dtype=torch.float64) * 2.0 - 1.0) * bound
        mats.append(torch.cat([w, torch.zeros(1, fan_out, dtype=torch.float64)], dim=0))
    return mats


class _DataOrder:
    """The seeded validation split and the per-epoch shuffles of the training rows."""

    def __init__(self, n_samples: int, validation_fraction: float, base_seed: int):
        self._gen = torch.Generator().manual_seed(base_seed)
        n_val = int(math.ceil(validation_fraction * n_samples))
        perm = torch.randperm(n_samples, generator=self._gen)
        self.val_idx = perm[:n_val]
        self.train_idx = perm[n_val:]

    def epoch(self) -> torch.Tensor:
        """Positions into ``train_idx`` in this epoch's order."""
        return torch.randperm(len(self.train_idx), generator=self._gen)


def _batches(n: int, batch_size: int) -> list[tuple[int, int]]:
    return [(s, min(s + batch_size, n)) for s in range(0, n, batch_size)]


@dataclass(frozen=True)
class _Member:
    index: int  # position in the grid (cv_results_ row)
    depth: int
    width: int
    lr: float
    seed: int


# ----------------------------------------------------------------------------------------------
# the stacked trainer
# ----------------------------------------------------------------------------------------------
def _stack_width(width: int) -> int:
    """Width a stack holding members up to ``width`` neurons wide is padded to.

    MKL's small matrix products are markedly slower when the layer width is not a multiple of
    4: one layer (forward and backward) of 12 members cost 63 us at width 10 and 38 us at
    width 12 on the benchmark machine, and widths 6, 9-11, 13 and 14 were all slower than the
    next multiple of 4. From 16 neurons on the extra arithmetic outweighs that (20 -> 24
    measured slower), so wider layers are left alone. The padding is exact (see _Stack).
    """
    return width if width >= 16 else 4 * math.ceil(width / 4)


class _Buffers:
    """Activations and their gradients of one stack for one batch size, preallocated.

    Kept small so that a wide stack's step stays in cache: the pre-activation gradient
    ``dz`` is only needed inside its layer, so one buffer serves every layer; a forward-only
    pass (validation) needs no ``z`` per layer either and alternates two activation buffers.
    """

    def __init__(self, stack: "_Stack", batch: int, backward: bool = True):
        kw = dict(dtype=stack.dtype, device=stack.device)
        H, n = stack.width, stack.n_rows
        # h[l]: (n_l, batch, H + 1), post-ReLU activations with a trailing column of ones
        if backward:
            self.h = [torch.ones(n_l, batch, H + 1, **kw) for n_l in n]
            self.z = [torch.empty(n_l, batch, H, **kw) for n_l in n]
            self.dh = [torch.empty(n_l, batch, H, **kw) for n_l in n]
            dz = torch.empty(n[0], batch, H, **kw)
            self.dz = [dz[:n_l] for n_l in n]
        else:
            pair = [torch.ones(n[0], batch, H + 1, **kw) for _ in range(2)]
            z = torch.empty(n[0], batch, H, **kw)
            self.h = [pair[l % 2][:n_l] for l, n_l in enumerate(n)]
            self.z = [z[:n_l] for n_l in n]
            self.dh, self.dz = [], []


def _pass_calls(
    s: "_Stack", b: _Buffers, x: torch.Tensor, out: torch.Tensor, dout: torch.Tensor | None = None
) -> tuple[list, list]:
    """A stack's forward pass and, given ``dout``, its backward pass as lists of bound calls.

    A step is a fixed sequence of tensor operations on fixed buffers, so it is bound once
    (``functools.partial``) and then run as a bare loop: an operation costs a few microseconds
    here, and Python bookkeeping around each would add as much again. Only the first forward
    call and the last backward call read ``x`` (the first layer's input and weight gradient).

    Parameters
    ----------
    x : Tensor of shape (batch, n_in + 1)
        Inputs with a trailing column of ones (the bias input).
    out : Tensor of shape (n_members, batch, n_out)
        Where the forward pass writes the outputs.
    dout : Tensor of shape (n_members, batch, n_out), optional
        Gradient of the loss with respect to ``out``, written before the backward calls run.
    """
    H = s.width
    batch = x.shape[0]
    x_in = x.expand(s.n_rows[0], batch, x.shape[1])  # the same rows for every member
    h, z, dh, dz = b.h, b.z, b.dh, b.dz
    layer_in = [x_in] + [h[l - 1][: s.n_rows[l]] for l in range(1, s.depth)]  # inputs of layer l
    W, W_t, gW = s.W, s.W_t, s.gW
    V, gV = s.W[-1], s.gW[-1]  # output layer, stored transposed: (n_members, n_out, H + 1)
    exits = {l: (r0, r1) for l, r0, r1 in s.exits}

    fwd = []
    for l in range(s.depth):
        fwd.append(partial(torch.bmm, layer_in[l], W[l], out=z[l]))
        fwd.append(partial(torch.clamp_min, z[l], 0.0, out=h[l][..., :H]))
        if l in exits:  # members of depth l + 1 read out now, while h[l] is at hand
            r0, r1 = exits[l]
            fwd.append(partial(torch.bmm, h[l][r0:r1], V[r0:r1].transpose(1, 2), out=out[r0:r1]))
    if dout is None:
        return fwd, []
    bwd = []
    for l, r0, r1 in s.exits:
        # the output layer's gradient, transposed like its weights: dout^T h
        bwd.append(partial(torch.bmm, dout[r0:r1].transpose(1, 2), h[l][r0:r1], out=gV[r0:r1]))
        bwd.append(partial(torch.bmm, dout[r0:r1], V[r0:r1, :, :H], out=dh[l][r0:r1]))
    for l in range(s.depth - 1, -1, -1):
        # ReLU backward: dz = dh where z > 0, else 0
        bwd.append(partial(_relu_backward, dh[l], z[l], 0.0, grad_input=dz[l]))
        bwd.append(partial(torch.bmm, layer_in[l].transpose(1, 2), dz[l], out=gW[l]))
        if l > 0:
            # rows from n_rows[l] on of dh[l-1] were written by the exits after layer l-1
            bwd.append(partial(torch.bmm, dz[l], W_t[l], out=dh[l - 1][: s.n_rows[l]]))
    return fwd, bwd


def _pad_into(target: torch.Tensor, mat: torch.Tensor) -> None:
    # mat: (fan_in + 1, fan_out) true size, bias in its last row; target is wider/taller
    fan_in, fan_out = mat.shape[0] - 1, mat.shape[1]
    target[:fan_in, :fan_out].copy_(mat[:fan_in])
    target[-1, :fan_out].copy_(mat[-1])


def _unpad(view: torch.Tensor, fan_in: int, fan_out: int) -> torch.Tensor:
    return torch.cat([view[:fan_in, :fan_out], view[-1:, :fan_out]], dim=0)


class _Stack:
    """Grid members trained side by side, in one flat buffer of parameters; rows deepest first.

    Hidden layer ``l`` is one ``torch.bmm`` over the first ``n_rows[l]`` members (those
    deeper than ``l``), and each member goes to the output layer right after its own last
    hidden layer, so no depth is padded. Members may differ in width: the stack is
    ``width`` wide and a narrower member's extra neurons have zero weights and biases. They
    stay exactly zero (a neuron with zero input weights has pre-activation 0, ReLU'(0) = 0, so
    every gradient touching it is 0, and Adam leaves a weight with zero gradient at 0), so a
    member computes exactly the network it would be alone.

    Build one with :meth:`start` (initial weights) or :meth:`without` (drop stopped members).

    Parameters
    ----------
    members : sequence of _Member
    width : int
        Padded width, at least every member's width.
    n_in, n_out : int
    dtype, device
        Torch dtype and device of every buffer.
    """

    def __init__(
        self,
        members: Sequence[_Member],
        width: int,
        n_in: int,
        n_out: int,
        dtype: torch.dtype,
        device: torch.device,
    ):
        self.members = sorted(members, key=lambda m: (-m.depth, m.index))
        self.n_members = len(self.members)
        if width < max(m.width for m in self.members):
            raise ValueError("a stack must be at least as wide as its widest member")
        self.width = width
        self.depth = self.members[0].depth  # deepest member
        self.n_in, self.n_out = n_in, n_out
        self.dtype, self.device = dtype, device
        self.index = np.array([m.index for m in self.members], dtype=np.int64)  # grid position of each row
        depths = [m.depth for m in self.members]
        # n_rows[l]: members deeper than l, i.e. those that compute hidden layer l
        self.n_rows = [sum(d > l for d in depths) for l in range(self.depth)]
        # members of depth l + 1 leave after hidden layer l: rows [n_rows[l + 1], n_rows[l])
        bounds = self.n_rows + [0]
        self.exits = [(l, bounds[l + 1], bounds[l]) for l in range(self.depth) if bounds[l + 1] < bounds[l]]

        H = width
        self._shapes = [(n, (n_in if l == 0 else H) + 1, H) for l, n in enumerate(self.n_rows)]
        # the output layer transposed, (n_out, H + 1) per member: with n_out (3) as the
        # product's inner rather than outer size its three products are 1.6-3x faster in MKL
        self._shapes.append((self.n_members, n_out, H + 1))
        sizes = [math.prod(s) for s in self._shapes]
        self._offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        n_par = int(self._offsets[-1])
        kw = dict(dtype=dtype, device=device)
        # flat buffers: parameters, the same divided by their learning rate (what Adam steps,
        # see _Grid._adam_calls), gradients, Adam's moments, each element's learning rate, and
        # every member's weights at its best epoch so far; zeros = padding
        self.theta, self.phi, self.grad, self.m, self.v, self.lr, self.best = (torch.zeros(n_par, **kw) for _ in range(7))
        self.W = self._views(self.theta)
        self.gW = self._views(self.grad)
        self._best_views = self._views(self.best)
        # backward needs the hidden W without their bias row, transposed: (n_l, width, fan_in)
        self.W_t = [w[:, :-1, :].transpose(1, 2) for w in self.W[:-1]]

    @classmethod
    def start(
        cls,
        members: Sequence[_Member],
        params: Sequence[Sequence[torch.Tensor]],
        width: int,
        n_in: int,
        n_out: int,
        dtype: torch.dtype,
        device: torch.device,
    ) -> "_Stack":
        """A stack at its members' initial weights.

        Parameters
        ----------
        params : sequence of list of Tensor
            Per member (same order as ``members``), its ``depth + 1`` augmented matrices at
            their true size (see :func:`_init_member`).
        """
        st = cls(members, width, n_in, n_out, dtype, device)
        init = {m.index: p for m, p in zip(members, params)}
        lr_views = st._views(st.lr)
        for r, mem in enumerate(st.members):
            for target, mat in zip(st._member_views(st.W, r), init[mem.index]):
                _pad_into(target, mat.to(dtype=dtype, device=device))
            for target in st._member_views(lr_views, r):
                target.fill_(mem.lr)
        torch.div(st.theta, st.lr, out=st.phi)  # every element belongs to a member: lr > 0
        st.best.copy_(st.theta)
        return st

    def without(self, rows: Sequence[int]) -> "_Stack":
        """This stack minus ``rows``: the others keep their weights, moments and best weights."""
        gone = set(int(r) for r in rows)
        keep = [r for r in range(self.n_members) if r not in gone]
        new = _Stack([self.members[r] for r in keep], self.width, self.n_in, self.n_out, self.dtype, self.device)
        # rows stay sorted deepest first, so a layer's kept rows are the kept r below its n_rows
        layers = list(range(new.depth)) + [len(self._shapes) - 1]
        rows_of = [torch.tensor([r for r in keep if r < self._shapes[l][0]], dtype=torch.long, device=self.device)
                   for l in layers]
        for buf_old, buf_new in ((self.theta, new.theta), (self.phi, new.phi), (self.m, new.m), (self.v, new.v),
                                 (self.lr, new.lr), (self.best, new.best)):
            old_views, new_views = self._views(buf_old), new._views(buf_new)
            for l_new, (l_old, idx) in enumerate(zip(layers, rows_of)):
                torch.index_select(old_views[l_old], 0, idx, out=new_views[l_new])
        return new

    # -- layout ---------------------------------------------------------------------------
    def _views(self, flat: torch.Tensor) -> list[torch.Tensor]:
        """Per-layer views (hidden layers, then the output layer) into a flat buffer."""
        o = self._offsets
        return [flat[o[i] : o[i + 1]].view(shape) for i, shape in enumerate(self._shapes)]

    def _member_views(self, views: list[torch.Tensor], row: int) -> list[torch.Tensor]:
        """A member's padded augmented matrices: (fan_in_pad + 1, fan_out_pad) each."""
        depth = self.members[row].depth
        return [views[l][row] for l in range(depth)] + [views[-1][row].T]

    def _true_sizes(self, row: int) -> list[tuple[int, int]]:
        mem = self.members[row]
        fans = [self.n_in] + [mem.width] * mem.depth
        return [(fans[l], mem.width) for l in range(mem.depth)] + [(mem.width, self.n_out)]

    def member_snapshot(self, row: int) -> list[torch.Tensor]:
        """Copies of a member's current augmented matrices at their true size."""
        views = self._member_views(self.W, row)
        return [_unpad(v, fi, fo) for v, (fi, fo) in zip(views, self._true_sizes(row))]

    def member_best(self, row: int) -> list[torch.Tensor]:
        """Copies of a member's augmented matrices at its best epoch, at their true size."""
        views = self._member_views(self._best_views, row)
        return [_unpad(v, fi, fo) for v, (fi, fo) in zip(views, self._true_sizes(row))]

    def keep_best(self, improved: np.ndarray) -> None:
        """Copy the current weights of the rows flagged in ``improved`` (n_members,) into ``best``."""
        if improved.all():
            self.best.copy_(self.theta)
        elif improved.any():
            # one masked copy per layer rather than one per member and matrix
            mask = torch.from_numpy(improved).to(self.device).view(-1, 1, 1)
            for w, best in zip(self.W, self._best_views):
                torch.where(mask[: w.shape[0]], w, best, out=best)


class _Grid:
    """Every stack of a grid search trained in lockstep, one step of all of them at a time.

    An epoch's shuffled training rows are gathered once for all stacks, the loss gradient is
    one set of operations over the outputs of every member, and one multi-tensor fused Adam
    call updates every stack: per step, only the layers cost operations per stack. The whole
    epoch is bound once into a flat list of calls, rebound when a stack loses members.

    Parameters
    ----------
    stacks : list of _Stack
    x_train : Tensor of shape (n_train, n_in + 1)
        Training inputs with a trailing column of ones.
    y_train : Tensor of shape (n_train, n_out)
    batches : list of (int, int)
        Start and end of each step's rows within an epoch's order.
    x_val : Tensor of shape (n_val, n_in + 1)
    y_val : Tensor of shape (n_val, n_out)
    out_weights : ndarray of shape (n_out,)
        Loss weight of each output, summing to 1.
    """

    def __init__(
        self,
        stacks: Sequence[_Stack],
        *,
        x_train: torch.Tensor,
        y_train: torch.Tensor,
        batches: Sequence[tuple[int, int]],
        x_val: torch.Tensor,
        y_val: torch.Tensor,
        out_weights: np.ndarray,
    ):
        self.stacks = list(stacks)
        dtype, device = x_train.dtype, x_train.device
        kw = dict(dtype=dtype, device=device)
        n_out = y_train.shape[1]
        self._x_train, self._y_train = x_train, y_train
        self._X, self._Y = torch.empty_like(x_train), torch.empty_like(y_train)  # this epoch's rows, in order
        self._batches = list(batches)
        # every member's outputs in one buffer per batch size (a stack keeps its first rows when
        # it shrinks; the rows of stopped members are computed on but never read)
        self._base = list(np.cumsum([0] + [st.n_members for st in self.stacks])[:-1])
        n_total = sum(st.n_members for st in self.stacks)
        sizes = sorted({e - b for b, e in self._batches})
        self._out = {s: torch.zeros(n_total, s, n_out, **kw) for s in sizes}
        self._dout = {s: torch.zeros(n_total, s, n_out, **kw) for s in sizes}
        # weighted L1 loss averaged over the batch: dL/dout = sign(out - y) * w / batch
        # (sign(0) = 0, as autograd's abs)
        self._grad_scale = {s: torch.as_tensor(out_weights / s, **kw) for s in sizes}
        self._x_val = x_val
        self._y_val = y_val.cpu().numpy().astype(np.float64)  # (n_val, n_out)
        self._out_val = torch.zeros(n_total, len(x_val), n_out, **kw)
        self._step_t = torch.zeros((), dtype=torch.float32, device=device)  # fused Adam reads it
        self._one = torch.ones((), dtype=torch.float32, device=device)  # add_(1.0) is 3x slower
        self._t = 0  # Adam steps taken (the unfused fallback's bias correction)
        self._calls = [self._bind(i) for i in range(len(self.stacks))]
        self._plan: list | None = None

    # -- binding ----------------------------------------------------------------------------
    def _bind(self, i: int) -> tuple[list[tuple[list, list]], list]:
        """Stack ``i``'s forward and backward calls for every step of an epoch, and its validation."""
        st, r0 = self.stacks[i], self._base[i]
        rows = slice(r0, r0 + st.n_members)
        per_size = {}
        for size in self._out:
            buf = _Buffers(st, size)
            fwd, bwd = _pass_calls(st, buf, self._X[:size], self._out[size][rows], self._dout[size][rows])
            per_size[size] = (buf, fwd, bwd)
        steps = []
        for b, e in self._batches:
            # the step's rows are a view of the epoch's gathered rows: only the two calls that
            # read the input differ between steps of one batch size
            buf, fwd, bwd = per_size[e - b]
            x_in = self._X[b:e].expand(st.n_rows[0], e - b, self._X.shape[1])
            first = partial(torch.bmm, x_in, st.W[0], out=buf.z[0])
            last = partial(torch.bmm, x_in.transpose(1, 2), buf.dz[0], out=st.gW[0])
            steps.append(([first] + fwd[1:], bwd[:-1] + [last]))
        val, _ = _pass_calls(st, _Buffers(st, len(self._x_val), backward=False), self._x_val, self._out_val[rows])
        return steps, val

    def _adam_calls(self) -> list:
        if _fused_adam is None:
            return [self._adam_unfused]
        # Adam with a learning rate per member, in one kernel call for every stack: the kernel
        # takes a single lr, so it steps phi = theta / lr with lr = 1 (phi -= m_hat / (sqrt(v_hat)
        # + eps)), and theta = lr * phi follows, which is theta -= lr * m_hat / (...) up to
        # rounding. That is 10 passes over the parameters per step instead of 12 for a step
        # direction in a zeroed buffer scaled into theta, and a wide stack's step is memory
        # bound; grouping the members' chunks by lr instead means ~80 tensors per call at
        # ~2 us each. A weight with zero gradient gets a zero step: padding stays 0.
        phi = [st.phi for st in self.stacks]
        calls = [
            partial(self._step_t.add_, self._one),
            partial(
                _fused_adam, phi, [st.grad for st in self.stacks], [st.m for st in self.stacks],
                [st.v for st in self.stacks], [], [self._step_t] * len(phi),
                lr=1.0, beta1=_BETA1, beta2=_BETA2, weight_decay=0.0, eps=_EPS, amsgrad=False, maximize=False,
            ),
        ]
        return calls + [partial(torch.mul, st.phi, st.lr, out=st.theta) for st in self.stacks]

    def _adam_unfused(self) -> None:
        # same arithmetic as torch.optim.Adam (single-tensor path) with a per-element lr
        self._t += 1
        bc1 = 1.0 - _BETA1**self._t
        bc2_sqrt = math.sqrt(1.0 - _BETA2**self._t)
        for st in self.stacks:
            g = st.grad
            st.m.lerp_(g, 1.0 - _BETA1)
            st.v.mul_(_BETA2).addcmul_(g, g, value=1.0 - _BETA2)
            denom = torch.sqrt(st.v).div_(bc2_sqrt).add_(_EPS)
            st.phi.addcdiv_(st.m, denom, value=-1.0 / bc1)
            torch.mul(st.phi, st.lr, out=st.theta)

    def _epoch_plan(self) -> list:
        adam = self._adam_calls()
        plan: list = []
        for k, (b, e) in enumerate(self._batches):
            out, dout = self._out[e - b], self._dout[e - b]
            for steps, _ in self._calls:
                plan += steps[k][0]
            plan += [partial(torch.sub, out, self._Y[b:e], out=dout), dout.sign_, partial(dout.mul_, self._grad_scale[e - b])]
            for steps, _ in self._calls:
                plan += steps[k][1]
            plan += adam
        return plan

    # -- passes -----------------------------------------------------------------------------
    def train_epoch(self, perm: torch.Tensor) -> None:
        """One epoch of Adam steps of every member; ``perm`` orders the training rows."""
        if self._plan is None:
            self._plan = self._epoch_plan()
        torch.index_select(self._x_train, 0, perm, out=self._X)
        torch.index_select(self._y_train, 0, perm, out=self._Y)
        for call in self._plan:
            call()

    def validation_mae(self) -> list[np.ndarray]:
        """Per stack, per-member, per-output MAE on the validation rows, each (n_members, n_out)."""
        for _, val in self._calls:
            for call in val:
                call()
        out = self._out_val.cpu().numpy()  # (n_total, n_val, n_out)
        maes = []
        for st, r0 in zip(self.stacks, self._base):
            err = out[r0 : r0 + st.n_members].astype(np.float64) - self._y_val  # (n_members, n_val, n_out)
            maes.append(np.abs(err, out=err).mean(axis=1))
        return maes

    def drop(self, i: int, rows: Sequence[int]) -> None:
        """Take ``rows`` out of stack ``i`` (the stack goes when none is left)."""
        st = self.stacks[i]
        if len(rows) == st.n_members:
            del self.stacks[i], self._base[i], self._calls[i]
        else:
            self.stacks[i] = st.without(rows)
            self._calls[i] = self._bind(i)
        self._plan = None


@dataclass
class _GridResult:
    """What training the grid leaves behind, indexed by grid position."""

    best_loss: np.ndarray  # (G,) least validation loss (scaled, weighted); inf if never finite
    best_mae: np.ndarray  # (G, n_out) per-output validation MAE at that epoch (scaled units)
    best_epoch: np.ndarray  # (G,) 1-based epoch of best_loss
    n_epochs: np.ndarray  # (G,) epochs run
    curves: np.ndarray  # (G, epochs run) validation loss per epoch, NaN once stopped
    best_weights: dict[int, list[torch.Tensor]]  # member -> augmented matrices at best_epoch


def _start_grid(Xs: np.ndarray, Ys: np.ndarray, order: _DataOrder, base_seed: int, cfg: dict[str, Any]) -> _Grid:
    """Every grid member at its initial weights, stacked and bound for training.

    Parameters
    ----------
    Xs, Ys : ndarray of shape (n, n_in), (n, n_out)
        Standardised inputs and outputs (all rows; ``order`` says which are validation).
    order : _DataOrder
        Split and batch order.
    base_seed : int
    cfg : dict
        Checked hyper-parameters (see ``DNNEstimator._check_params``).
    """
    n_in, n_out = Xs.shape[1], Ys.shape[1]
    dtype, device = cfg["dtype"], cfg["device"]
    Xt = torch.as_tensor(Xs, dtype=dtype, device=device)
    Yt = torch.as_tensor(Ys, dtype=dtype, device=device)
    tr, va = order.train_idx.to(device), order.val_idx.to(device)
    ones = torch.ones(len(Xt), 1, dtype=dtype, device=device)
    Xa = torch.cat([Xt, ones], dim=1)  # (n, n_in + 1): inputs with the bias input 1
    weights = cfg["weights"]  # (n_out,), sums to 1
    members = [_Member(i, d, w, lr, _member_seed(base_seed, d, w)) for i, (d, w, lr) in enumerate(cfg["grid"])]
    # members differing only in learning rate start from the same weights (same seed)
    inits = {(m.depth, m.width): _init_member(n_in, n_out, m.depth, m.width, m.seed) for m in members}
    # one stack per (padded) width: merging widths saves operations per step but pads the
    # narrow members, which run longest, to the cost of the wide ones
    groups: dict[int, list[_Member]] = {}
    for m in members:
        groups.setdefault(_stack_width(m.width), []).append(m)
    stacks = [
        _Stack.start(group, [inits[(m.depth, m.width)] for m in group], width, n_in, n_out, dtype, device)
        for width, group in groups.items()
    ]
    return _Grid(
        stacks, x_train=Xa[tr], y_train=Yt[tr], batches=_batches(len(tr), cfg["batch_size"]),
        x_val=Xa[va], y_val=Yt[va], out_weights=weights,
    )


def _train_grid(Xs: np.ndarray, Ys: np.ndarray, order: _DataOrder, base_seed: int, cfg: dict[str, Any]) -> _GridResult:
    """Train every grid member side by side, each with its own early stopping (arguments as
    :func:`_start_grid`)."""
    grid = _start_grid(Xs, Ys, order, base_seed, cfg)
    n_out, weights, device = Ys.shape[1], cfg["weights"], cfg["device"]
    G, max_epochs, patience, tol = len(cfg["grid"]), cfg["max_epochs"], cfg["patience"], cfg["tol"]
    res = _GridResult(
        best_loss=np.full(G, np.inf),
        best_mae=np.full((G, n_out), np.nan),
        best_epoch=np.zeros(G, dtype=np.int64),
        n_epochs=np.zeros(G, dtype=np.int64),
        curves=np.empty((G, 0)),
        best_weights={},
    )
    # one row per epoch run, stacked at the end: a (G, max_epochs) table up front took
    # 3.8 GB for max_epochs=10**7 (the default grid) before the first epoch, whatever
    # early stopping would have ended
    rows: list[np.ndarray] = []

    def keep_members(st: _Stack, rows: Sequence[int]) -> None:
        # the best weights of members that ever had a finite validation loss
        for r in rows:
            if np.isfinite(res.best_loss[st.index[r]]):
                res.best_weights[int(st.index[r])] = st.member_best(int(r))

    for epoch in range(1, max_epochs + 1):
        grid.train_epoch(order.epoch().to(device))
        rows.append(np.full(G, np.nan))
        # backwards, so that a stack dropped from the grid does not shift the ones still to come
        for i, mae in reversed(list(enumerate(grid.validation_mae()))):
            st = grid.stacks[i]
            idx = st.index
            loss = mae @ weights  # (n_members,)
            res.n_epochs[idx] = epoch
            rows[-1][idx] = loss
            finite = np.isfinite(loss)
            improved = finite & (loss < res.best_loss[idx] - tol)
            better = idx[improved]
            res.best_loss[better], res.best_mae[better], res.best_epoch[better] = loss[improved], mae[improved], epoch
            st.keep_best(improved)
            # epochs since the last gain (best_epoch starts at 0); a diverged member (NaN/inf)
            # cannot recover: stop it at once
            stopped = np.flatnonzero((epoch - res.best_epoch[idx] >= patience) | ~finite)
            keep_members(st, stopped)
            if len(stopped):
                grid.drop(i, stopped)
        if not grid.stacks:
            break
    for st in grid.stacks:  # still running at max_epochs
        keep_members(st, range(st.n_members))
    res.curves = np.stack(rows, axis=1)
    return res


# ----------------------------------------------------------------------------------------------
# hyper-parameter checks
# ----------------------------------------------------------------------------------------------
def _int_grid(value: Any, name: str, maximum: int | None = None) -> tuple[int, ...]:
    values = [value] if isinstance(value, numbers.Number) else value
    if isinstance(values, (str, bytes, dict)):
        raise ValidationError(f"{name} must be an integer >= 1 or a sequence of them, got {value!r}")
    try:
        values = list(values)
    except TypeError:
        raise ValidationError(f"{name} must be an integer >= 1 or a sequence of them, got {value!r}") from None
    if not values:
        raise ValidationError(f"{name} must not be empty")
    out = []
    for v in values:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral) or int(v) < 1:
            raise ValidationError(f"{name} must hold integers >= 1, got {v!r}")
        if maximum is not None and int(v) > maximum:
            raise ValidationError(f"{name} must hold integers <= {maximum:,}, got {v!r}")
        out.append(int(v))
    return tuple(dict.fromkeys(out))


def _float_grid(value: Any, name: str) -> tuple[float, ...]:
    values = [value] if isinstance(value, numbers.Number) else value
    if isinstance(values, (str, bytes, dict)):
        raise ValidationError(f"{name} must be a number > 0 or a sequence of them, got {value!r}")
    try:
        values = list(values)
    except TypeError:
        raise ValidationError(f"{name} must be a number > 0 or a sequence of them, got {value!r}") from None
    if not values:
        raise ValidationError(f"{name} must not be empty")
    out = []
    for v in values:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real) or not (math.isfinite(v) and v > 0):
            raise ValidationError(f"{name} must hold finite numbers > 0, got {v!r}")
        out.append(float(v))
    return tuple(dict.fromkeys(out))


def _check_int(value: Any, name: str, minimum: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) or int(value) < minimum:
        raise ValidationError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _flush_denormal_is_on() -> bool:
    # torch has a setter but no getter; with flushing on, a subnormal literal reads back as 0
    return bool(torch.tensor([1e-320], dtype=torch.float64)[0] == 0)


def _check_device_usable(device: torch.device) -> None:
    """Refuse a device this torch build cannot train on, before any work.

    ``torch.device("cuda")`` is accepted by a CPU-only build; the first tensor put there
    raised AssertionError ("Torch not compiled with CUDA enabled") from inside training, and
    the "meta" device (shapes only) failed with NotImplementedError when weights were read.
    """
    if device.type == "meta":
        raise ValidationError("device 'meta' holds no data and cannot train a network; use 'cpu' or a GPU")
    try:
        torch.zeros(1, device=device)
    except (RuntimeError, AssertionError, TypeError, ValueError) as exc:
        raise ValidationError(f"device {str(device)!r} cannot be used by this torch build ({exc})") from None


@contextmanager
def _torch_cpu_settings(n_threads: int | None) -> Iterator[None]:
    """Thread count and denormal flushing for a fit; the caller's settings come back after.

    Flushing matters: Adam's moments of a weight whose gradient stays 0 (a dead ReLU) decay
    geometrically into subnormal floats, and arithmetic on those is ~5x slower on x86; the
    optimiser step of a stack was measured at 66 us with them and 14 us flushed. Values that
    small (< 1e-38 in float32) do not change any weight.
    """
    threads = torch.get_num_threads()
    flushing = _flush_denormal_is_on()
    if n_threads is not None:
        torch.set_num_threads(int(n_threads))
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_flush_denormal(flushing)
        torch.set_num_threads(threads)


# ----------------------------------------------------------------------------------------------
# the estimator
# ----------------------------------------------------------------------------------------------
class DNNEstimator(MapEstimatorMixin, RegressorMixin, BaseEstimator):
    """Task->meta map by ReLU networks, the paper's grid search trained in one pass.

    Every combination of ``hidden_layers`` x ``neurons`` x ``learning_rates`` is trained
    (Adam, weighted L1 loss, mini-batches, early stopping on a seeded validation split) and
    the member with the least validation loss is kept, with its weights at its best epoch.
    The kept network is *not* refitted on all rows: the paper does not mention a refit, and
    the validation rows serve early stopping and selection only.

    Inputs and outputs are standardised inside (mean and standard deviation of all rows passed
    to ``fit``); predictions come back in the caller's units. Same data and ``random_state``
    give a bitwise identical model on the same machine and torch build.

    Typical use: ``X`` = task parameters ``(r, alpha)``, ``y`` = meta parameters
    ``(R, beta, h)``, as in the paper; or ``X = (r, alpha, h)``, ``y = (R, beta)``.

    Parameters
    ----------
    hidden_layers : int or sequence of int, default (3, 5, 7, 8)
        Numbers of hidden layers to try.
    neurons : int or sequence of int, default (10, 20, 32, 64)
        Neurons per hidden layer to try (every hidden layer of a network has the same width).
    learning_rates : float or sequence of float, default (0.01, 0.001, 0.0005)
        Adam learning rates to try.
    batch_size : int, default 32
        Mini-batch size (the last batch of an epoch may be smaller).
    max_epochs : int, default 1000
        Upper bound on the epochs of every member.
    patience : int, default 10
        A member stops after this many epochs in a row without validation gain.
    tol : float, default 0.0
        A gain means a validation loss below the member's best so far minus ``tol`` (scaled
        units). 0 is the paper's (and Keras's) rule: any decrease counts.
    validation_fraction : float, default 0.2
        Share of the rows set aside (``ceil(fraction * n)`` rows, chosen at random) for early
        stopping and selection.
    output_weights : array_like of shape (n_outputs,), optional
        Relative importance of each output in the loss, e.g. the PCA-based importance of the
        paper; normalised to sum 1. Default: equal weights.
    random_state : int, RandomState or None, default 0
        Seeds the validation split, the batch order and every member's initial weights.
    device : str, default "cpu"
        Torch device used for training (prediction always runs in NumPy).
    dtype : {"float32", "float64"}, default "float32"
        Training precision. The kept weights are stored as float64 either way.
    n_threads : int or None, default 1
        Torch intra-op threads while training (restored afterwards); None leaves torch's
        setting. One thread is the default because every operation here is small: on a
        shared two-core machine two threads made a fit 15-20x *slower* (OpenMP workers
        waiting for each other) and were never more than ~1.3x faster. The fit also flushes
        subnormal floats to zero while it runs (see ``_torch_cpu_settings``). Results do not
        depend on either.

    Attributes
    ----------
    best_params_ : dict
        ``{"hidden_layers": int, "neurons": int, "learning_rate": float}`` of the kept network.
    best_index_ : int
        Its row in ``cv_results_``.
    best_val_mae_ : float
        Its validation loss: the ``output_weights``-weighted mean over outputs of the MAE on
        standardised outputs, at its best epoch. This is the selection criterion; it is unit
        free, so outputs in metres and radians can be averaged.
    cv_results_ : dict of ndarray
        One entry per grid member (usable as ``pandas.DataFrame(cv_results_)``): ``params``,
        ``param_hidden_layers``, ``param_neurons``, ``param_learning_rate``, ``val_mae``
        (selection criterion), ``val_mae_output_<k>`` (MAE of output k in the caller's units,
        Eq. 7 of the paper), ``best_epoch``, ``n_epochs`` (epochs run), ``stopped_early``,
        ``rank_val_mae``.
    validation_curves_ : ndarray of shape (n_members, n_epochs_max)
        Validation loss after every epoch of every member, NaN after it stopped.
    coefs_, intercepts_ : list of ndarray
        Weights (fan_in, fan_out) and biases (fan_out,) of the kept network, layer by layer.
    n_outputs_ : int
    x_mean_, x_scale_ : ndarray of shape (n_features_in_,)
    y_mean_, y_scale_ : ndarray of shape (n_outputs_,)
        Standardisation applied inside (outputs are returned in the caller's units).
    output_weights_ : ndarray of shape (n_outputs_,)
        The normalised loss weights used.
    fit_time_ : float
        Seconds spent in training (all members).
    n_features_in_, input_min_, input_max_
        See :class:`~dmpmanifold.estimators._base.MapEstimatorMixin`.
    """

    _format_version = 1

    def __init__(
        self,
        hidden_layers: int | Sequence[int] = (3, 5, 7, 8),
        neurons: int | Sequence[int] = (10, 20, 32, 64),
        learning_rates: float | Sequence[float] = (0.01, 0.001, 0.0005),
        batch_size: int = 32,
        max_epochs: int = 1000,
        patience: int = 10,
        tol: float = 0.0,
        validation_fraction: float = 0.2,
        output_weights: Any = None,
        random_state: Any = 0,
        device: str = "cpu",
        dtype: str = "float32",
        n_threads: int | None = 1,
    ):
        self.hidden_layers = hidden_layers
        self.neurons = neurons
        self.learning_rates = learning_rates
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.patience = patience
        self.tol = tol
        self.validation_fraction = validation_fraction
        self.output_weights = output_weights
        self.random_state = random_state
        self.device = device
        self.dtype = dtype
        self.n_threads = n_threads

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        return tags

    # -- checks -------------------------------------------------------------------------------
    def _grid(self) -> list[tuple[int, int, float]]:
        layers = _int_grid(self.hidden_layers, "hidden_layers", MAX_HIDDEN_LAYERS)
        widths = _int_grid(self.neurons, "neurons", MAX_NEURONS)
        rates = _float_grid(self.learning_rates, "learning_rates")
        n = len(layers) * len(widths) * len(rates)
        if n > MAX_GRID_MEMBERS:
            raise ValidationError(f"the grid has {n:,} members; the limit is {MAX_GRID_MEMBERS:,} (MAX_GRID_MEMBERS)")
        return list(itertools.product(layers, widths, rates))

    def _check_params(self, n_out: int) -> dict[str, Any]:
        grid = self._grid()
        batch_size = _check_int(self.batch_size, "batch_size", 1)
        max_epochs = _check_int(self.max_epochs, "max_epochs", 1)
        patience = _check_int(self.patience, "patience", 1)
        if isinstance(self.tol, (bool, np.bool_)) or not isinstance(self.tol, numbers.Real):
            raise ValidationError(f"tol must be a number >= 0, got {self.tol!r}")
        tol = float(self.tol)
        if not (math.isfinite(tol) and tol >= 0):
            raise ValidationError(f"tol must be a finite number >= 0, got {self.tol!r}")
        frac = self.validation_fraction
        if isinstance(frac, bool) or not isinstance(frac, numbers.Real) or not (0.0 < frac < 1.0):
            raise ValidationError(f"validation_fraction must be a number in (0, 1), got {frac!r}")
        if self.n_threads is not None:
            _check_int(self.n_threads, "n_threads", 1)
        if self.dtype not in _DTYPES:
            raise ValidationError(f"dtype must be one of {sorted(_DTYPES)}, got {self.dtype!r}")
        try:
            device = torch.device(self.device)
        except (RuntimeError, TypeError):
            raise ValidationError(f"device must name a torch device such as 'cpu', got {self.device!r}") from None
        if self.output_weights is None:
            weights = np.full(n_out, 1.0 / n_out)
        else:
            try:
                weights = np.asarray(self.output_weights, dtype=np.float64)
            except (TypeError, ValueError):
                raise ValidationError(f"output_weights must be numeric, got {self.output_weights!r}") from None
            if weights.shape != (n_out,):
                raise ValidationError(
                    f"output_weights must have shape ({n_out},) (one per output), got {weights.shape}"
                )
            if not np.all(np.isfinite(weights)) or np.any(weights < 0) or weights.sum() <= 0:
                raise ValidationError(f"output_weights must be finite, >= 0 and not all zero, got {weights.tolist()}")
            weights = weights / weights.sum()
        return dict(
            grid=grid,
            batch_size=batch_size,
            max_epochs=max_epochs,
            patience=patience,
            tol=tol,
            fraction=float(frac),
            dtype=_DTYPES[self.dtype],
            device=device,
            weights=weights,
        )

    def _base_seed(self) -> int:
        if isinstance(self.random_state, numbers.Integral) and not isinstance(self.random_state, bool):
            return int(self.random_state)
        return int(check_random_state(self.random_state).randint(0, 2**31 - 1))

    # -- fit ----------------------------------------------------------------------------------
    def fit(self, X: Any, y: Any) -> "DNNEstimator":
        """Train every grid member and keep the one with the least validation loss.

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features)
            Task parameters, e.g. ``(r, alpha)`` (or ``(r, alpha, h)``).
        y : array_like of shape (n_samples,) or (n_samples, n_outputs)
            Meta parameters, e.g. ``(R, beta, h)``.

        Returns
        -------
        self
        """
        # scikit-learn's check_array casts True to 1.0 and "0.5" to 0.5, also in a list or a
        # DataFrame column (this estimator's own copy of the check looked at arrays only)
        for name, value in (("X", X), ("y", y)):
            refuse_casts(value, name)
        try:
            X, y = validate_data(
                self, X, y, multi_output=True, y_numeric=True, dtype=np.float64, ensure_min_samples=2
            )
        except ValueError as exc:
            raise ValidationError(str(exc)) from None
        y_1d = y.ndim == 1
        Y = y.reshape(-1, 1) if y_1d else y  # (n, n_out)
        n, n_in = X.shape
        n_out = Y.shape[1]
        cfg = self._check_params(n_out)
        _check_device_usable(cfg["device"])  # in fit only: a map trained on a GPU loads and predicts anywhere
        base_seed = self._base_seed()

        if not (np.abs(X) <= MAX_INPUT_ABS).all():  # what predict refuses: not learned from either
            raise ValidationError(f"X holds |value| > {MAX_INPUT_ABS:.0e}, which predict refuses; rescale the inputs")
        # a constant column carries no information; scale 1 keeps it finite
        x_mean, x_scale = X.mean(axis=0), column_scale(X, "X", getattr(self, "feature_names_in_", None))
        y_mean, y_scale = Y.mean(axis=0), column_scale(Y, "y")
        Xs = (X - x_mean) / x_scale  # (n, n_in)
        Ys = (Y - y_mean) / y_scale  # (n, n_out)

        order = _DataOrder(n, cfg["fraction"], base_seed)
        if len(order.train_idx) == 0:
            raise ValidationError(
                f"X has {n} rows: too few for validation_fraction={cfg['fraction']} (no training rows left)"
            )
        t0 = time.perf_counter()
        # inference mode: no autograd bookkeeping at all, which makes each of the many small
        # tensor operations of a step ~30 % cheaper than under no_grad
        with _torch_cpu_settings(self.n_threads), torch.inference_mode():
            res = _train_grid(Xs, Ys, order, base_seed, cfg)
        self.fit_time_ = time.perf_counter() - t0
        best_loss, best_weights = res.best_loss, res.best_weights

        if not best_weights:
            raise ValidationError("every grid member diverged (non-finite validation loss); lower learning_rates")
        best = int(np.argmin(best_loss))  # ties: the first in grid order
        weights = cfg["weights"]
        mats = [m.cpu().numpy().astype(np.float64) for m in best_weights[best]]
        self.coefs_ = [m[:-1].copy() for m in mats]  # (fan_in, fan_out)
        self.intercepts_ = [m[-1].copy() for m in mats]  # (fan_out,)
        self.n_outputs_ = n_out
        self._y_1d = bool(y_1d)
        self.x_mean_, self.x_scale_ = x_mean, x_scale
        self.y_mean_, self.y_scale_ = y_mean, y_scale
        self.output_weights_ = weights
        self.best_index_ = best
        d, w, lr = cfg["grid"][best]
        self.best_params_ = {"hidden_layers": d, "neurons": w, "learning_rate": lr}
        self.best_val_mae_ = float(best_loss[best])
        self.validation_curves_ = res.curves[:, : int(res.n_epochs.max())]
        self.cv_results_ = self._results_table(
            cfg["grid"], best_loss, res.best_mae * y_scale, res.best_epoch, res.n_epochs, cfg["max_epochs"]
        )
        self._record_support(X)
        return self

    @staticmethod
    def _results_table(grid, loss, mae_units, best_epoch, n_epochs, max_epochs) -> dict[str, Any]:
        rank = np.empty(len(grid), dtype=np.int64)
        rank[np.argsort(loss, kind="stable")] = np.arange(1, len(grid) + 1)
        table: dict[str, Any] = {
            "params": [{"hidden_layers": d, "neurons": w, "learning_rate": lr} for d, w, lr in grid],
            "param_hidden_layers": np.array([g[0] for g in grid], dtype=np.int64),
            "param_neurons": np.array([g[1] for g in grid], dtype=np.int64),
            "param_learning_rate": np.array([g[2] for g in grid], dtype=np.float64),
            "val_mae": np.asarray(loss, dtype=np.float64),
        }
        for k in range(mae_units.shape[1]):
            table[f"val_mae_output_{k}"] = mae_units[:, k].astype(np.float64)
        table["best_epoch"] = np.asarray(best_epoch, dtype=np.int64)
        table["n_epochs"] = np.asarray(n_epochs, dtype=np.int64)
        table["stopped_early"] = np.asarray(n_epochs, dtype=np.int64) < max_epochs
        table["rank_val_mae"] = rank
        return table

    # -- predict ------------------------------------------------------------------------------
    def predict(self, X: Any) -> np.ndarray:
        """Meta parameters for task parameters ``X``, in the units of the ``y`` given to fit.

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features_in_)

        Returns
        -------
        ndarray of shape (n_samples, n_outputs_), or (n_samples,) if fit saw a 1-D ``y``
        """
        if not hasattr(self, "coefs_"):
            raise NotFittedError(f"This {type(self).__name__} instance is not fitted yet; call fit first")
        if type(X) is np.ndarray and X.ndim == 2 and X.dtype == np.float64 and not hasattr(self, "feature_names_in_"):
            # the run-time path (one query per throw): the same checks as validate_data below,
            # without its general conversion machinery, which costs ~10x the network itself
            if X.shape[1] != self.n_features_in_:
                raise ValidationError(
                    f"X has {X.shape[1]} features, but {type(self).__name__} is expecting "
                    f"{self.n_features_in_} features as input"
                )
            if not (np.abs(X) <= MAX_INPUT_ABS).all():  # also False for NaN
                raise ValidationError(f"X contains NaN, infinity or |value| > {MAX_INPUT_ABS:.0e}")
        else:
            refuse_casts(X, "X")
            try:
                X = validate_data(self, X, reset=False, dtype=np.float64)
            except ValueError as exc:
                raise ValidationError(str(exc)) from None
            if not (np.abs(X) <= MAX_INPUT_ABS).all():
                raise ValidationError(f"X contains NaN, infinity or |value| > {MAX_INPUT_ABS:.0e}")
        y = self._forward_numpy(X)
        if not np.isfinite(y).all():
            raise ValidationError("X is too large for this network: the prediction overflows")
        return y

    def _forward_numpy(self, X: np.ndarray) -> np.ndarray:
        h = (X - self.x_mean_) / self.x_scale_  # (n, n_in)
        last = len(self.coefs_) - 1
        for k, (w, b) in enumerate(zip(self.coefs_, self.intercepts_)):
            h = h @ w + b
            if k < last:
                np.maximum(h, 0.0, out=h)
        y = h * self.y_scale_ + self.y_mean_  # (n, n_out)
        return y[:, 0] if self._y_1d else y

    # -- persistence --------------------------------------------------------------------------
    def _get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        params = {k: to_jsonable(v) for k, v in self.get_params(deep=False).items()}
        if not isinstance(params["random_state"], (int, type(None))):
            params["random_state"] = None  # a RandomState object cannot go into JSON
        table = {k: v for k, v in self.cv_results_.items() if k != "params"}
        meta = {
            # replaces the base's JSON-converted get_params() (same, plus RandomState -> None)
            "params": params,
            "n_outputs": int(self.n_outputs_),
            "y_1d": bool(self._y_1d),
            "n_layers": len(self.coefs_),
            "best_index": int(self.best_index_),
            "best_params": self.best_params_,
            "best_val_mae": float(self.best_val_mae_),
            "cv_params": self.cv_results_["params"],
            "cv_columns": sorted(table),
            "fit_time": float(self.fit_time_),
        }
        if hasattr(self, "feature_names_in_"):
            meta["feature_names_in"] = [str(f) for f in self.feature_names_in_]
        arrays = {
            "x_mean": self.x_mean_,
            "x_scale": self.x_scale_,
            "y_mean": self.y_mean_,
            "y_scale": self.y_scale_,
            "output_weights": self.output_weights_,
            "validation_curves": self.validation_curves_,
        }
        for k, (w, b) in enumerate(zip(self.coefs_, self.intercepts_)):
            arrays[f"coef_{k}"] = w
            arrays[f"intercept_{k}"] = b
        for col, values in table.items():
            arrays[f"cv_{col}"] = np.asarray(values)
        return meta, arrays

    def _set_state(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        """Restore the fitted network from a loaded bundle, checking every field against what
        :meth:`fit` writes (shapes chain, the kept network is the grid member it names, ...)."""
        where = "DNNEstimator"  # the loader puts the folder in front
        f = ModelFields(meta, where)
        # JSON gave lists back for the tuple hyper-parameters
        for name in ("hidden_layers", "neurons", "learning_rates"):
            value = getattr(self, name)
            if isinstance(value, list):
                setattr(self, name, tuple(value))
        n_in = int(self.n_features_in_)
        n_out = f.int("n_outputs", 1, 10_000)
        try:
            cfg = self._check_params(n_out)
        except ValidationError as exc:
            raise f.fail("params", f"holds a value fit refuses: {exc}") from None
        grid = cfg["grid"]
        y_1d = f.bool("y_1d")
        if y_1d and n_out != 1:
            raise f.fail("y_1d", f"is true with n_outputs = {n_out}")
        rs = self.random_state
        if rs is not None and (isinstance(rs, bool) or not isinstance(rs, numbers.Integral)):
            raise f.fail("params", f"holds random_state {rs!r}; a saved network has an integer or null")
        # compared as canonical JSON, so that true is not 1 and 2.0 is not 2
        canon = lambda v: json.dumps(v, sort_keys=True)  # noqa: E731
        want = [{"hidden_layers": d, "neurons": w, "learning_rate": lr} for d, w, lr in grid]
        if canon(f.get("cv_params")) != canon(want):
            raise f.fail("cv_params", "is not the grid of the hyper-parameters in 'params'")
        best = f.int("best_index", 0, len(grid) - 1)
        if canon(f.get("best_params")) != canon(want[best]):
            raise f.fail("best_params", f"must be the grid member best_index = {best}: {want[best]}")
        depth, width, _ = grid[best]
        n_layers = f.int("n_layers", 1, MAX_HIDDEN_LAYERS + 1)
        if n_layers != depth + 1:
            raise f.fail("n_layers", f"is {n_layers}; the kept network has {depth} hidden layers, so {depth + 1}")
        self.best_val_mae_ = f.real("best_val_mae", 0.0)
        self.fit_time_ = f.real("fit_time", 0.0)
        fans = [n_in] + [width] * depth + [n_out]
        # bounds far beyond anything training writes, under which a prediction stays finite
        w_max = dict(minimum=-_MAX_WEIGHT, maximum=_MAX_WEIGHT)
        self.coefs_ = [model_array(arrays, f"coef_{k}", where, (fans[k], fans[k + 1]), **w_max) for k in range(n_layers)]
        self.intercepts_ = [model_array(arrays, f"intercept_{k}", where, (fans[k + 1],), **w_max) for k in range(n_layers)]
        extra = sorted(k for k in arrays if k.startswith(("coef_", "intercept_"))
                       and not (k.rsplit("_", 1)[1].isdigit() and int(k.rsplit("_", 1)[1]) < n_layers))
        if extra:
            raise f.fail("n_layers", f"is {n_layers}, but the file holds more layers: {extra}")
        self.n_outputs_ = n_out
        self._y_1d = y_1d
        self.x_mean_ = model_array(arrays, "x_mean", where, (n_in,), **w_max)
        self.x_scale_ = model_array(arrays, "x_scale", where, (n_in,), minimum=0.0, exclusive_minimum=True,
                                    maximum=_MAX_WEIGHT)
        self.y_mean_ = model_array(arrays, "y_mean", where, (n_out,), **w_max)
        self.y_scale_ = model_array(arrays, "y_scale", where, (n_out,), minimum=0.0, exclusive_minimum=True,
                                    maximum=_MAX_WEIGHT)
        ow = model_array(arrays, "output_weights", where, (n_out,), minimum=0.0)
        if not np.allclose(ow, cfg["weights"], rtol=1e-12, atol=0.0):
            raise ModelFileError(f"{where}: array 'output_weights' differs from params.output_weights normalised")
        self.output_weights_ = ow
        # a diverged member's losses may be infinite; none is negative
        self.validation_curves_ = model_array(arrays, "validation_curves", where, (len(grid), None), finite=False, allow_nan=True,
                                              minimum=0.0)
        self.best_index_ = best
        self.best_params_ = dict(want[best])
        columns = f.get("cv_columns")
        expected_cols = sorted(
            ["param_hidden_layers", "param_neurons", "param_learning_rate", "val_mae", "best_epoch", "n_epochs",
             "stopped_early", "rank_val_mae"] + [f"val_mae_output_{k}" for k in range(n_out)])
        if columns != expected_cols:
            raise f.fail("cv_columns", f"must be {expected_cols}")
        self.cv_results_ = {"params": want}
        for col in columns:
            key = f"cv_{col}"
            if key not in arrays:
                raise ModelFileError(f"{where}: array {key!r} is missing from arrays.npz")
            a = np.asarray(arrays[key])
            floats = col.startswith("val_mae") or col == "param_learning_rate"
            kinds = "b" if col == "stopped_early" else ("f" if floats else "i")
            if a.shape != (len(grid),) or a.dtype.kind not in kinds:
                raise ModelFileError(f"{where}: array {key!r} must be {len(grid)} values of the results table")
            self.cv_results_[col] = a
        table = self.cv_results_
        for col, k in (("param_hidden_layers", 0), ("param_neurons", 1), ("param_learning_rate", 2)):
            if not np.array_equal(table[col], [g[k] for g in grid]):
                raise ModelFileError(f"{where}: array 'cv_{col}' is not the grid of 'params'")
        for col in columns:
            if col.startswith("val_mae") and not np.all(table[col] >= 0):  # inf for a diverged member; never NaN
                raise ModelFileError(f"{where}: array 'cv_{col}' holds negative or NaN losses")
        if not np.array_equal(np.sort(table["rank_val_mae"]), np.arange(1, len(grid) + 1)):
            raise ModelFileError(f"{where}: array 'cv_rank_val_mae' is not a ranking 1..{len(grid)}")
        if table["val_mae"][best] != self.best_val_mae_ or best != int(np.argmin(table["val_mae"])):
            raise f.fail("best_val_mae", "is not the least validation loss of the results table at best_index")
        if not (np.all(table["n_epochs"] >= 1) and np.all(table["best_epoch"] >= 0)
                and np.all(table["best_epoch"] <= table["n_epochs"])):
            raise ModelFileError(f"{where}: arrays 'cv_best_epoch'/'cv_n_epochs' are not epoch counts")
        names = f.get("feature_names_in", None)
        if names is not None:
            if not isinstance(names, list) or len(names) != n_in or not all(isinstance(x, str) for x in names) \
                    or len(set(names)) != n_in:
                raise f.fail("feature_names_in", f"must be {n_in} distinct strings")
            self.feature_names_in_ = np.asarray(names, dtype=object)
