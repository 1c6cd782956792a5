"""Regimes over GP-HSMM units: a sticky HMM on the sequence of unit classes."""

import warnings
from numbers import Integral, Real

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, ClusterMixin, clone
from sklearn.exceptions import ConvergenceWarning
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted

from sksew.metrics import adjusted_rand_score
from sksew.segmentation._boundaries import refine_change_points
from sksew.segmentation._gphsmm import GPHSMMSegmenter
from sksew.segmentation._regime_kernels import (
    forward_backward,
    viterbi_path,
    viterbi_path_min_length,
)
from sksew.utils._sklearn_compat import Interval, StrOptions, _fit_context
from sksew.utils._time import DURATION_TYPES, duration_frames
from sksew.utils._trials import carried_rate, restore_labels
from sksew.utils._warnings import warn

__all__ = ["RegimeSegmenter"]

# Bounds of the learnt switch probability: a switch is never impossible, and a
# regime lasts at least about two units on average.
_SWITCH_RANGE = (1e-6, 0.5)

# Durations are turned into frames at the unit model's rate: messages name it.
_UNIT_MODEL = "the unit model (RegimeSegmenter's segmenter)"
# The default unit model's lengths on trials that carry their rate: the
# primitives of human motion (a reach, a stride), as in the user guide.
_UNIT_DURATIONS = {"min_length": "0.4s", "max_length": "2.5s", "mean_length": "1.2s"}


def _default_unit_model(fs):
    """The unit model of ``segmenter=None``: ``GPHSMMSegmenter(split_classes=
    False)``, with the lengths of `_UNIT_DURATIONS` when the trials carry a
    rate ``fs`` (else its lengths in frames)."""
    if fs is None:
        return GPHSMMSegmenter(split_classes=False)
    return GPHSMMSegmenter(split_classes=False, **_UNIT_DURATIONS)


def _transition_log_probs(n_regimes, switch):
    """Log transition matrix: stay with ``1 - switch``, else any other regime."""
    if n_regimes == 1:
        return np.zeros((1, 1))
    trans = np.full((n_regimes, n_regimes), switch / (n_regimes - 1))
    np.fill_diagonal(trans, 1.0 - switch)
    return np.log(trans)


def _initial_regimes(n_units, n_regimes, rng):
    """Random contiguous blocks (``2 n_regimes`` per trial), random regimes."""
    n_blocks = min(2 * n_regimes, n_units)
    cuts = np.sort(rng.choice(np.arange(1, n_units), n_blocks - 1, replace=False))
    sizes = np.diff(np.r_[0, cuts, n_units])
    return np.repeat(rng.randint(0, n_regimes, n_blocks), sizes)


def _forward_warnings(caught):
    """Re-issue the unit models' warnings once each, at the user's call.

    ``caught`` holds one list of recorded warnings per unit model; a warning
    raised by several models is issued once, saying by how many.
    """
    counts = {}
    for records in caught:
        for w in records:
            key = (w.category, str(w.message))
            counts[key] = counts.get(key, 0) + 1
    for (category, message), count in counts.items():
        if len(caught) > 1:
            message = f"{message} (in {count} of {len(caught)} unit models)"
        warn(message, category)


def _mutual_agreement(labelings):
    """Mean adjusted Rand index of every labelling with the others (1.0 alone)."""
    n = len(labelings)
    if n == 1:
        return np.ones(1)
    ari = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1, n):
            ari[i, j] = ari[j, i] = adjusted_rand_score(labelings[i], labelings[j])
    return ari.sum(axis=1) / (n - 1)


class _RegimeEM:
    """EM of the regime HMM on the unit-class sequences of all trials."""

    def __init__(self, units, n_unit_classes, n_regimes, prior, switch):
        self.units = units
        self.n_unit_classes = n_unit_classes
        self.n_regimes = n_regimes
        self.prior = prior
        self.learn_switch = switch == "auto"
        self.switch = 0.05 if self.learn_switch else float(switch)
        self.n_steps = sum(max(len(u) - 1, 0) for u in units)

    def m_step(self, posteriors, expected_trans):
        counts = np.zeros((self.n_regimes, self.n_unit_classes))
        first = np.zeros(self.n_regimes)
        for u, post in zip(self.units, posteriors):
            np.add.at(counts.T, u, post)
            first += post[0]
        emission = counts + self.prior
        self.log_emission = np.log(emission / emission.sum(axis=1, keepdims=True))
        self.log_start = np.log((first + 1.0) / (first.sum() + self.n_regimes))
        if self.learn_switch and self.n_steps and self.n_regimes > 1:
            switches = expected_trans.sum() - np.trace(expected_trans)
            self.switch = float(np.clip(switches / self.n_steps, *_SWITCH_RANGE))
        self.log_trans = _transition_log_probs(self.n_regimes, self.switch)

    def e_step(self):
        posteriors, total, expected = [], 0.0, np.zeros((self.n_regimes,) * 2)
        for u in self.units:
            post, trans, ll = forward_backward(
                u, self.log_emission, self.log_start, self.log_trans
            )
            posteriors.append(post)
            expected += trans
            total += ll
        # The smoothed M-step maximises the posterior under Dirichlet priors
        # (emission_prior + 1 on every emission row, 2 on the start vector);
        # EM raises this objective at every iteration.
        log_prior = self.prior * self.log_emission.sum() + self.log_start.sum()
        return posteriors, expected, total + log_prior

    def run(self, rng, max_iter, tol):
        eye = np.eye(self.n_regimes)
        posteriors = [
            eye[_initial_regimes(len(u), self.n_regimes, rng)] for u in self.units
        ]
        expected = np.zeros((self.n_regimes,) * 2)
        for u, post in zip(self.units, posteriors):
            expected += post[:-1].T @ post[1:]
        history = []
        for _ in range(max_iter):
            self.m_step(posteriors, expected)
            posteriors, expected, ll = self.e_step()
            history.append(ll)
            if len(history) > 1 and history[-1] - history[-2] <= tol * abs(history[-1]):
                return history, True
        # The parameters are those at which history[-1] was evaluated.
        return history, False


class RegimeSegmenter(ClusterMixin, BaseEstimator):
    """Segment trials into long regimes, each a mix of recurring GP-HSMM units.

    A two-level model in the spirit of double articulation: a
    :class:`GPHSMMSegmenter` cuts every trial into short *units* (motion
    primitives) and labels each with one of its classes; above it, a hidden
    Markov model over the sequence of units groups them into `n_regimes`
    *regimes*. Each regime emits unit classes with its own probabilities
    (a regime is a characteristic mix of primitives, e.g. one phase of a
    sewing task), and the regime rarely changes from one unit to the next,
    so a regime boundary needs the evidence of many units. The regime HMM is
    fitted by expectation-maximisation with restarts; regimes are assigned by
    the Viterbi algorithm, one per unit, and every frame takes the regime of
    its unit.

    Parameters
    ----------
    n_regimes : int, default=2
        Number of regimes R.
    segmenter : GPHSMMSegmenter, default=None
        The unit model, cloned and fitted on `X`. ``None`` means
        ``GPHSMMSegmenter(split_classes=False)``: the split moves divide the
        unit classes anew in every unit model, which the regimes pay for (see
        the user guide). On a :class:`~sksew.io.Trials` that carries its
        rate, its unit lengths are those of human motion, as durations
        (``min_length="0.4s", max_length="2.5s", mean_length="1.2s"``); on
        other input, the GP-HSMM's defaults in frames. Its `n_classes` is the
        number of unit classes; its `random_state`, if ``None``, is drawn
        from `random_state`.
    switch_probability : float in (0, 1) or "auto", default="auto"
        Probability that the regime changes between two consecutive units;
        a change goes to any other regime with equal probability. ``"auto"``
        learns it by maximum likelihood, bounded to ``[1e-6, 0.5]``. A fixed
        small value (e.g. ``1 / units per regime``) makes regimes longer.
    emission_prior : float, default=0.5
        Pseudo-count added to every regime's count of every unit class before
        normalising (additive smoothing), so no unit class is impossible in
        a regime.
    n_unit_models : int, default=1
        Number of unit models fitted, each with its own seed and its own
        regime model. The one kept is the consensus: the regime labelling
        with the highest mean adjusted Rand index with the others (the
        minimum-risk choice under that agreement). Costs one GP-HSMM fit per
        model; more than one makes the result less dependent on the seed,
        since a single GP-HSMM fit can settle in a poor segmentation (see the
        user guide).
    n_init : int, default=10
        Number of EM restarts of the regime model, each from random
        contiguous blocks of units; the restart with the highest final
        `log_likelihood_` is kept.
    max_iter : int, default=100
        Most EM iterations per restart.
    tol : float, default=1e-6
        Stop a restart when the log-likelihood rises by at most this fraction
        of its magnitude.
    boundary_window : int, str or "auto", default="auto"
        Largest move, in frames or as a duration (``"2s"``), of a regime
        boundary from the unit boundary where the regime model puts it to the
        best change point of the frames around it (a kernel change-point
        search, see Notes), in `labels_`, `segments_` and :meth:`predict`,
        where that lowers the kernel cost of the frames by more than
        ``log(n) / 2``. ``"auto"`` means the unit model's `max_length_` (a
        regime change can fall anywhere inside the unit next to it); ``0``
        keeps the unit boundaries. Regimes, their order and the unit model are
        unchanged.
    min_regime_length : int, str or "auto", default="auto"
        Fewest frames of a run of one regime, in frames or as a duration
        (``"4s"``): the regimes are the most probable sequence among those
        whose every run lasts at least this long (see Notes). ``"auto"``
        means three mean unit lengths (``3 * segmenter_.mean_length_``): a
        regime is a run of several units. Set it to about half the shortest
        activity expected; ``0`` leaves every run of units free. A trial
        shorter than this is one run.
    random_state : int, RandomState instance or None, default=None
        Seeds the regime restarts and, when its own is ``None``, the unit
        models. Pass an int for reproducible output across calls.

    Attributes
    ----------
    segmenter_ : GPHSMMSegmenter
        The fitted unit model (the consensus one, see `n_unit_models`);
        ``segmenter_.labels_`` holds the unit class of every frame.
    labels_ : list of ndarray of shape (n_frames_i,)
        Regime of every frame of every training trial, as
        ``segmenter_.labels_`` holds their unit classes; equal to
        ``predict(X)``.
    emission_probability_ : ndarray of shape (n_regimes, n_unit_classes)
        Probability of each unit class in each regime.
    switch_probability_ : float
        Probability of a regime change between consecutive units.
    start_probability_ : ndarray of shape (n_regimes,)
        Probability of each regime for the first unit of a trial.
    transition_matrix_ : ndarray of shape (n_regimes, n_regimes)
        ``p(r | r')`` at ``[r', r]`` between consecutive units.
    boundary_window_ : int
        Largest move of a regime boundary by the refinement, in frames.
    min_regime_length_ : int
        Fewest frames of a run of one regime.
    unit_model_agreement_ : ndarray of shape (n_unit_models,)
        Mean adjusted Rand index of each unit model's regime labelling with
        the others' (``[1.0]`` for a single model); `segmenter_` is the one
        with the highest.
    log_likelihood_ : ndarray of shape (n_iter,)
        Per EM iteration of the kept restart, the objective EM raises:
        ``log p(units)`` of the training trials' unit-class sequences plus
        the log Dirichlet priors that the smoothing of the emission and
        start probabilities amounts to (see Notes).
    n_iter_ : int
        Number of EM iterations of the kept restart.
    n_channels_in_ : int
        Number of channels per frame seen during :term:`fit`.
    n_features_in_ : int
        Number of frames per trial, only when fitted on a 2-D array.

    See Also
    --------
    GPHSMMSegmenter : The unit model.
    sksew.metrics.covering_score : Score regime boundaries against reference.

    Notes
    -----
    **Model.** With the units ``u_1..u_M`` of a trial (their classes, from
    the unit model's Viterbi segmentation), regimes ``z_1..z_M`` follow a
    Markov chain with ``p(z_1 = r)`` = `start_probability_` and
    ``p(z_m = z_{m-1}) = 1 - s``, ``p(z_m = r) = s / (R - 1)`` for every
    other ``r`` (``s`` = `switch_probability_`), and ``p(u_m | z_m = r) =
    phi[r, u_m]`` (`emission_probability_`). EM alternates forward-backward
    posteriors of the regimes with ``phi[r, u] ∝ E[n_ru] + emission_prior``,
    the start probabilities (add-one smoothed) and, with ``"auto"``, ``s =
    E[switches] / (M - 1)``: maximum a posteriori estimates under
    Dirichlet priors with concentrations ``emission_prior + 1`` (emission
    rows) and 2 (start), so EM raises the log-likelihood plus these log
    priors, which `log_likelihood_` records and the restarts compare.
    Units, not frames, are the observations: a long unit counts once, so the
    evidence for a regime grows with the number of primitives seen, not with
    the frame rate.

    **Boundaries.** The regime model puts a regime change at a unit
    boundary, and the unit next to the change is often the transition
    between two activities, claimed by either side: the change can be off
    by up to a unit. With `boundary_window` ``w > 0`` each regime boundary
    ``b`` (in order, the earlier ones already moved) is moved to the single
    change point ``t``, ``|t - b| <= w``, that best splits the unit model's
    standardised, smoothed positions (not its velocities) of the frames
    from ``b - 4w`` to ``b + 4w`` (clipped to the neighbouring regime
    boundaries) into two segments under the Gaussian-kernel cost of kernel
    change-point detection: each segment costs ``sum ||phi(z_i) -
    mean phi||²`` in the kernel's feature space, the kernel width set by the
    median heuristic on those frames. The move is made only if it lowers the
    cost by more than ``log(n) / 2`` (``n`` frames in the trial) below that
    of the split at the unit boundary, the BIC price (in log-likelihood
    units) of the one parameter the frames estimate: where the frames do not
    show the change, the unit boundary stays. Every regime keeps at least
    the unit model's `min_length_` frames and the shortest regime's (below).
    The cost compares the distributions of the frames on the two sides,
    which is how change-point search places boundaries well; the regime
    model decides which changes there are (see the user guide,
    :ref:`regime-boundaries`).

    **Shortest regime.** With `min_regime_length` ``L > 0`` (by default
    three mean unit lengths) the regimes of a trial are its most probable
    regime path under the fitted model among the paths in which every run of
    one regime covers at least ``L`` frames (the whole trial if it is
    shorter): a semi-Markov Viterbi search over the units, exact, in
    ``O(M R²)``. The EM fit, `log_likelihood_` and
    :meth:`score` are those of the unconstrained model; the refinement keeps
    every run at least ``L`` frames long. A regime model with few units per
    activity switches for short stretches where the unit classes briefly
    look like another activity's, often at a trial's ends; the constraint
    removes these (see the user guide, :ref:`regime-boundaries`).

    **When to use it.** :class:`GPHSMMSegmenter` alone finds primitives; a
    recording of several activities, each a long run of many primitives
    (pinching then feeding, walking then running), has boundaries between
    activities that no single primitive shows. On the Time Series
    Segmentation Benchmark this two-level model finds change points far
    better than the GP-HSMM alone (see the user guide,
    ``docs/segmentation_benchmarks.rst``).

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.segmentation import GPHSMMSegmenter, RegimeSegmenter
    >>> rng = np.random.default_rng(0)
    >>> zero, pulse = np.zeros(6), np.r_[0, 1, 1, 1, 1, 0.0]
    >>> ramp = np.linspace(0, 1, 6)
    >>> # regime 0 mixes zeros and pulses, regime 1 mixes zeros and ramps
    >>> first = [[zero, pulse][i] for i in rng.integers(0, 2, 15)]
    >>> second = [[zero, ramp][i] for i in rng.integers(0, 2, 15)]
    >>> x = np.concatenate(first + second) + 0.02 * rng.normal(size=180)
    >>> units = GPHSMMSegmenter(3, min_length=4, max_length=8, mean_length=6,
    ...                         use_velocity=False, split_classes=False)
    >>> model = RegimeSegmenter(2, segmenter=units, random_state=0).fit([x])
    >>> model.labels_[0].shape
    (180,)
    >>> list(model.segments_.columns)
    ['trial', 'start', 'stop', 'regime', 'n_units']
    """

    _parameter_constraints: dict = {
        "n_regimes": [Interval(Integral, 1, None, closed="left")],
        "segmenter": [GPHSMMSegmenter, None],
        "switch_probability": [
            Interval(Real, 0, 1, closed="neither"),
            StrOptions({"auto"}),
        ],
        "emission_prior": [Interval(Real, 0, None, closed="neither")],
        "n_unit_models": [Interval(Integral, 1, None, closed="left")],
        "n_init": [Interval(Integral, 1, None, closed="left")],
        "max_iter": [Interval(Integral, 1, None, closed="left")],
        "tol": [Interval(Real, 0, None, closed="left")],
        "boundary_window": [
            Interval(Integral, 0, None, closed="left"),
            *DURATION_TYPES,
        ],
        "min_regime_length": [
            Interval(Integral, 0, None, closed="left"),
            *DURATION_TYPES,
        ],
        "random_state": ["random_state"],
    }

    def __init__(
        self,
        n_regimes=2,
        *,
        segmenter=None,
        switch_probability="auto",
        emission_prior=0.5,
        n_unit_models=1,
        n_init=10,
        max_iter=100,
        tol=1e-6,
        boundary_window="auto",
        min_regime_length="auto",
        random_state=None,
    ):
        self.n_regimes = n_regimes
        self.segmenter = segmenter
        self.switch_probability = switch_probability
        self.emission_prior = emission_prior
        self.n_unit_models = n_unit_models
        self.n_init = n_init
        self.max_iter = max_iter
        self.tol = tol
        self.boundary_window = boundary_window
        self.min_regime_length = min_regime_length
        self.random_state = random_state

    @_fit_context(prefer_skip_nested_validation=False)
    def fit(self, X, y=None):
        """Fit the unit model, then the regime model on its units.

        Parameters
        ----------
        X : trial collection
            As accepted by :meth:`GPHSMMSegmenter.fit`.
        y : None
            Ignored.

        Returns
        -------
        self : object
            Fitted estimator.
        """
        rng = check_random_state(self.random_state)
        if self.segmenter is None:
            base = _default_unit_model(carried_rate(X))
        else:
            base = clone(self.segmenter)
        if base.random_state is None:
            seeds = rng.randint(np.iinfo(np.int32).max, size=self.n_unit_models)
        else:
            # The first model keeps the given seed; the others draw from it.
            extra = check_random_state(base.random_state).randint(
                np.iinfo(np.int32).max, size=self.n_unit_models - 1
            )
            seeds = [base.random_state, *extra]
        fits, caught = [], []
        for seed in seeds:
            with warnings.catch_warnings(record=True) as records:
                warnings.simplefilter("always")
                fits.append(
                    self._fit_one(clone(base).set_params(random_state=seed), X, rng)
                )
            caught.append(records)
        _forward_warnings(caught)
        agreement = _mutual_agreement([fit[-1] for fit in fits])
        chosen = int(np.argmax(agreement))
        segmenter, (em, history, converged), regimes, labels = fits[chosen]
        if not converged:
            warn(
                f"The regime model's log-likelihood still rose by more than "
                f"tol={self.tol} of its value after max_iter={self.max_iter} EM "
                "iterations; raise max_iter.",
                ConvergenceWarning,
            )
        self.segmenter_ = segmenter
        for name in ("n_channels_in_", "n_features_in_"):
            if hasattr(segmenter, name):
                setattr(self, name, getattr(segmenter, name))
            elif hasattr(self, name):  # left from an earlier fit on other input
                delattr(self, name)
        self.unit_model_agreement_ = agreement
        self._set_regime_model(em, history)
        self.boundary_window_ = self._resolve_window(segmenter)
        self.min_regime_length_ = self._resolve_min_length(segmenter)
        segs, _ = segmenter._unit_segments()
        trials, _ = segmenter._check_input(X, reset=False)
        features = segmenter._features(segmenter._prepare(trials))
        self._edges = self._regime_edges(segs, regimes, features)
        self._regimes = regimes
        self.labels_ = self._frame_labels(self._edges, regimes)
        return self

    def _resolve_window(self, segmenter):
        if self.boundary_window == "auto":
            return int(segmenter.max_length_)
        return duration_frames(
            self.boundary_window,
            segmenter.fs_,
            "boundary_window",
            who=_UNIT_MODEL,
        )

    def _resolve_min_length(self, segmenter):
        if self.min_regime_length == "auto":
            return int(round(3 * segmenter.mean_length_))
        return duration_frames(
            self.min_regime_length,
            segmenter.fs_,
            "min_regime_length",
            who=_UNIT_MODEL,
        )

    @staticmethod
    def _decode(segs, units, params, min_frames):
        """Regime of every unit of every trial (runs of at least `min_frames`)."""
        if min_frames <= 1:
            return [viterbi_path(u, *params)[0] for u in units]
        return [
            viterbi_path_min_length(
                u, np.asarray(seg.lengths, dtype=np.int64), min_frames, *params
            )[0]
            for seg, u in zip(segs, units)
        ]

    def _regime_edges(self, segs, regimes, features):
        """First frame of every regime run and the trial's end, refined."""
        out = []
        width = max(self.segmenter_.min_length_, self.min_regime_length_)
        # The positions only: the velocities, high on both sides of the move
        # between two activities, pull the split towards the hand's stops.
        n_positions = self.segmenter_.n_channels_in_
        for (starts, lengths, _), reg, Z in zip(segs, regimes, features):
            first = np.flatnonzero(np.r_[True, reg[1:] != reg[:-1]])
            edges = np.r_[starts[first], starts[-1] + lengths[-1]].astype(np.int64)
            if first.size > 1 and self.boundary_window_:
                edges = refine_change_points(
                    np.ascontiguousarray(Z[:, :n_positions]),
                    edges,
                    self.boundary_window_,
                    width,
                    min_gain=0.5 * np.log(Z.shape[0]),
                )
            out.append(edges)
        return out

    def _fit_one(self, segmenter, X, rng):
        """Fit one unit model and the best of `n_init` regime restarts on it."""
        segmenter.fit(X)
        segs, _ = segmenter._unit_segments()
        units = [np.ascontiguousarray(seg.classes, dtype=np.int64) for seg in segs]
        best = None
        for _ in range(self.n_init):
            em = _RegimeEM(
                units,
                segmenter.n_classes,
                self.n_regimes,
                float(self.emission_prior),
                self.switch_probability,
            )
            history, converged = em.run(rng, self.max_iter, float(self.tol))
            if best is None or history[-1] > best[1][-1]:
                best = (em, history, converged)
        em = best[0]
        regimes = self._decode(
            segs,
            units,
            (em.log_emission, em.log_start, em.log_trans),
            self._resolve_min_length(segmenter),
        )
        # The consensus compares the unit-level regime labellings.
        labels = [np.repeat(reg, seg.lengths) for seg, reg in zip(segs, regimes)]
        return segmenter, best, regimes, labels

    def _set_regime_model(self, em, history):
        self.emission_probability_ = np.exp(em.log_emission)
        self.start_probability_ = np.exp(em.log_start)
        self.switch_probability_ = em.switch
        self.transition_matrix_ = np.exp(em.log_trans)
        self.log_likelihood_ = np.asarray(history)
        self.n_iter_ = len(history)

    def _log_params(self):
        return (
            np.log(self.emission_probability_),
            np.log(self.start_probability_),
            np.log(self.transition_matrix_),
        )

    @staticmethod
    def _frame_labels(edges, regimes):
        labels = []
        for e, reg in zip(edges, regimes):
            first = np.flatnonzero(np.r_[True, reg[1:] != reg[:-1]])
            labels.append(np.repeat(reg[first], np.diff(e)))
        return labels

    def _units(self, X):
        check_is_fitted(self)
        with warnings.catch_warnings(record=True) as records:
            warnings.simplefilter("always")
            segs, features, form = self.segmenter_._segment(X)
        _forward_warnings([records])
        units = [np.ascontiguousarray(seg.classes, dtype=np.int64) for seg in segs]
        return segs, units, features, form

    def predict(self, X):
        """Regime of every frame of new trials.

        Parameters
        ----------
        X : trial collection
            Trials with the channels seen in :meth:`fit`.

        Returns
        -------
        labels : list of ndarray of shape (n_frames_i,)
            Regime of every frame (an array of shape ``(n_trials, n_frames)``
            when `X` is a 2-D array).
        """
        check_is_fitted(self)
        segs, units, features, form = self._units(X)
        regimes = self._decode(segs, units, self._log_params(), self.min_regime_length_)
        edges = self._regime_edges(segs, regimes, features)
        return restore_labels(self._frame_labels(edges, regimes), form)

    def score(self, X, y=None):
        """Log-likelihood of the trials' unit-class sequences.

        ``sum_i log p(u_i)`` under the regime model, with the units ``u_i``
        found by the fitted unit model. It compares regime models that share
        one unit model (e.g. values of `n_regimes`), not unit models.

        Parameters
        ----------
        X : trial collection
            Trials with the channels seen in :meth:`fit`.
        y : None
            Ignored.

        Returns
        -------
        score : float
            Log-likelihood, higher is better.
        """
        check_is_fitted(self)
        _, units, _, _ = self._units(X)
        params = self._log_params()
        return float(sum(forward_backward(u, *params)[2] for u in units))

    @property
    def segments_(self):
        """Return the regimes of `labels_` as a table.

        Returns
        -------
        segments : pandas.DataFrame
            One row per run of one regime, with columns ``trial, start, stop,
            regime, n_units``: trial index, first frame, frame after the
            last, regime, and number of units in the run.
        """
        check_is_fitted(self)
        rows = []
        for trial, (edges, regimes) in enumerate(zip(self._edges, self._regimes)):
            first = np.flatnonzero(np.r_[True, regimes[1:] != regimes[:-1]])
            rows.append(
                pd.DataFrame(
                    {
                        "trial": np.full(first.size, trial, dtype=np.int64),
                        "start": edges[:-1].astype(np.int64),
                        "stop": edges[1:].astype(np.int64),
                        "regime": regimes[first].astype(np.int64),
                        "n_units": np.diff(np.r_[first, len(regimes)]).astype(np.int64),
                    }
                )
            )
        return pd.concat(rows, ignore_index=True)

    def __setstate__(self, state):
        """Restore a pickled model; one saved before `min_regime_length`
        existed decodes every run of units freely, as it did when fitted."""
        state = dict(state)
        state.setdefault("min_regime_length", 0)
        if "labels_" in state:
            state.setdefault("min_regime_length_", 0)
        super().__setstate__(state)

    def __sklearn_tags__(self):
        """Estimator tags: those of the unit model's input.

        Returns
        -------
        tags : sklearn.utils.Tags
            The tags of a clusterer; NaN is accepted when the unit model
            interpolates gaps.
        """
        tags = super().__sklearn_tags__()
        segmenter = self.segmenter if self.segmenter is not None else GPHSMMSegmenter()
        tags.input_tags.allow_nan = bool(segmenter.interpolate_gaps)
        return tags
