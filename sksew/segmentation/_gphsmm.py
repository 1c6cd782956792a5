"""Gaussian-process hidden semi-Markov model segmentation (GP-HSMM).

The estimator: input checks, features, length bounds, the restarts and the
final model. The Gibbs sampler is in ``_gphsmm_gibbs.py``, boundary refinement
in ``_boundaries.py`` and the numba kernels in ``_gphsmm_kernels.py``.
"""

from numbers import Integral, Real

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, ClusterMixin
from sklearn.exceptions import ConvergenceWarning
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted

from sksew.preprocessing._filter import butter_sos, default_padlen, filtfilt
from sksew.segmentation._boundaries import refine_boundaries
from sksew.segmentation._gp import index_kernel
from sksew.segmentation._gphsmm_coarse import auto_coarse_factor, fit_chains
from sksew.segmentation._gphsmm_gibbs import (
    LengthBounds,
    SamplerSettings,
    emission_tables,
    length_log_prior,
    log_marginal,
    log_probs,
    viterbi_segments,
)
from sksew.segmentation._gphsmm_kernels import (
    segment_log_likelihoods,
    segment_statistics,
)
from sksew.utils._sklearn_compat import Interval, StrOptions, _fit_context
from sksew.utils._time import DURATION_TYPES, duration_frames, is_duration, resolve_rate
from sksew.utils._trials import (
    carried_rate,
    check_trials,
    interpolate_gaps,
    restore_labels,
)
from sksew.utils._warnings import reset_warned, warn, warn_once

__all__ = ["GPHSMMSegmenter"]

# The "auto" settings when the lengths are durations (motion capture): a 6 Hz
# low-pass before the velocities (used above 15 Hz, where it is below 0.4 fs),
# and boundaries moved within 0.75 s (docs/segmentation.rst, settings guide).
_AUTO_SMOOTHING = 6.0
_AUTO_WINDOW = 0.75
# Restarts of n_init=None: with lengths in frames (the original work's
# setting) and with durations, where coarse-to-fine makes restarts cheap
# (docs/segmentation.rst, settings guide).
_AUTO_N_INIT = 3
_AUTO_N_INIT_TIMED = 8
_SEGMENT_COLUMNS = {
    "trial": np.int64,
    "start": np.int64,
    "stop": np.int64,
    "class": np.int64,
    "log_likelihood": np.float64,
}


# Standardised features beyond this are refused: their squares would leave
# float64 range in the emission densities (a trial far off the training scale).
_MAX_STANDARD_UNITS = 1e100


def _spread(centred):
    """Standard deviation of each column, computed without over- or underflow.

    Dividing by the largest magnitude first keeps the squares in range for data
    of any scale (1e-200 or 1e200), where ``std`` would give 0 or inf.
    """
    peak = np.abs(centred).max(axis=0) if len(centred) else np.zeros(centred.shape[1])
    safe = np.where(peak > 0, peak, 1.0)
    return peak * np.std(centred / safe, axis=0)


def _low_pass(trial, cutoff):
    """Zero-phase 4th-order Butterworth low-pass along the frames.

    ``cutoff`` is in cycles per frame (the cut-off in Hz over the frame rate);
    trials too short for the default padding are padded less.
    """
    if trial.shape[0] < 2:
        return trial
    sos = butter_sos(cutoff, 1.0, 4)
    return filtfilt(trial, sos, min(default_padlen(sos), trial.shape[0] - 1))


class GPHSMMSegmenter(ClusterMixin, BaseEstimator):
    """Unsupervised segmentation of trials into recurring motion classes.

    A Gaussian-process hidden semi-Markov model (GP-HSMM) [1]_, as used by the
    sewing paper [2]_ (section V-A, Eqs. 1-3): each trial is a sequence of
    segments; each segment belongs to one of `n_classes` motion classes and its
    frames are drawn from that class's Gaussian process (GP) over the index of
    the frame within the segment. Segments, their lengths and classes are
    inferred jointly by blocked Gibbs sampling with forward filtering-backward
    sampling; new trials are segmented by the Viterbi algorithm.

    Parameters
    ----------
    n_classes : int, default=5
        Largest number of motion classes C, an upper bound. The moves (see
        `merge_classes` and Notes) empty the classes the data does not need;
        the classes kept are `n_classes_used_`. The cost of a sweep grows
        linearly with C, that of the class moves about linearly with the
        classes in use.
    fs : float, default=None
        Sampling rate of the trials in Hz. ``None`` takes the rate the trials
        carry (a :class:`~sksew.io.Trials`, e.g. from
        :func:`sksew.io.to_trials`); it is needed when a length is a duration
        or `smoothing` is in Hz. A rate given here and carried by the trials
        but different is an error.
    min_length : int or str, default=3
        Shortest segment: a number of frames, or a duration such as ``"0.5s"``
        (the shortest motion you expect). Trials shorter than this are treated
        as a single segment (with a warning).
    max_length : int or str, default=20
        Longest segment (K, the number of GP indices), in frames or as a
        duration (``"3.5s"``); capped by each trial's length. The cost of a
        sweep grows linearly with it.
    mean_length : float or str, default=None
        Mean of the prior on segment lengths, in frames or as a duration
        (``"2s"``, the typical motion). ``None`` means the midpoint of
        `min_length` and `max_length`.
    length_cv : float or "poisson", default="poisson"
        Spread of the prior on segment lengths. ``"poisson"`` is the original
        work's Poisson prior in frames, whose standard deviation is
        ``sqrt(mean_length)`` frames: its width in seconds shrinks as the rate
        grows (for a 2 s mean, 0.18 s at 60 Hz, 0.13 s at 120 Hz, 0.09 s at
        240 Hz). A number is the coefficient of variation (standard deviation
        over mean) of a gamma prior with mean `mean_length`, truncated to
        ``[min_length, max_length]``: the same prior in seconds at any frame
        rate and at the coarse rate of `coarse_factor`. The prior is shared
        by all classes, and it is what keeps a motion from being split in
        two; ``0.1`` (the spread of a repeated human motion's duration) kept
        the motions of a 10-minute simulated session apart where the Poisson
        prior did not, but did no better on short sessions, and wider priors
        segmented worse (see the :ref:`settings guide <gphsmm-settings>`).
    use_velocity : bool, default=True
        Whether every frame also carries its velocity ``a_i = s_{i+1} - s_i``
        as extra GP outputs (the sewing paper's Eq. 2, see Notes).
    velocity_scale : float, default=1.0
        Weight of the velocity channels: after standardising each velocity
        channel to unit variance it is multiplied by `velocity_scale`, so
        ``1.0`` weighs a velocity like a position whatever the frame rate (at most
        ``1e6``).
    theta : tuple of 4 float, default=(1.0, 1.0, 0.0, 16.0)
        Kernel ``k(i, j) = theta0 exp(-theta1/2 (i-j)^2) + theta2 + theta3 i j``
        over the within-segment frame index (the original work's values).
    beta : float, "auto" or None, default=None
        Noise precision of the GP (noise variance ``1 / beta`` in units of
        the standardised data): the scatter of a class's frames about its
        mean, not the sensor noise. ``None`` means ``1.0`` when the lengths are
        durations (motion capture: repeated human motions of varying duration
        scatter by about one standard deviation about a start-aligned
        template) and the original work's ``10.0`` when they are frames.
        ``"auto"`` learns it: after every sweep, beta is set to the value in
        ``[1e-2, 1e4]`` that maximises the summed GP evidence of the classes'
        frames under the current segmentation (type-II maximum likelihood,
        starting from 10); the value used is `beta_`. See the
        :ref:`settings guide <gphsmm-settings>`.
    variance_as_std : bool, default=False
        Use the predictive variance where the Gaussian density expects the
        standard deviation, as a known implementation of the original work
        does. With the defaults this sharpens the emission about threefold;
        ``False`` is the correct predictive density.
    max_iter : int, default=20
        Most Gibbs sweeps (each resamples every trial once) per restart.
    tol : float, default=1e-3
        Stop a restart when at most this fraction of the frames changed class
        during a sweep (and no class-merge move was made). A restart also
        stops when the sampler is stationary: the mean joint log probability
        of its last 3 sweeps is no higher than that of the 3 before (with no
        class move in those 6), since a Gibbs sampler at its stationary
        distribution keeps moving boundaries by a frame or two.
    n_init : int or None, default=None
        Number of restarts from different random segmentations; the one with
        the highest final joint log probability (`log_likelihood_`) is kept.
        ``None`` means 8 when the lengths are durations (motion capture, where
        coarse-to-fine makes restarts cheap and the restart with the highest
        joint is the right one; see the :ref:`settings guide
        <gphsmm-settings>`) and 3 when they are frames.
    coarse_factor : int or "auto", default="auto"
        Coarse-to-fine: the restarts run on the means of blocks of
        `coarse_factor` frames, with every length divided by it; each
        restart's segmentation is put back on the input frames and refined
        there by Viterbi (hard-EM) passes, and the restart with the highest
        joint probability at the input rate is kept.
        `labels_`, the model and :meth:`predict` are at the input rate. ``1``
        samples at the input rate. ``"auto"`` means
        ``max(1, min(max_length_ // 64, min_length_ // 5))`` when the lengths
        are durations (6 for 0.5-3.5 s at 120 Hz: a coarse K of 70) and 1
        when they are frames. A factor the lengths or a trial cannot take
        (fewer than 2 coarse frames per segment) falls back to 1; the value
        used is `coarse_factor_`.
    block_length : int or str, default=None
        About how many frames (or how long, ``"30s"``) one Gibbs step
        resamples. Trials longer than this are resampled in stretches that
        begin and end at current segment boundaries, so that a single long
        recording still informs the class GPs while one of its stretches is
        resampled; shorter trials are resampled in groups of about this many
        frames, with the GPs refitted once per group. ``None`` means a quarter
        of all training frames; values below ``2 * max_length`` are raised to
        it.
    merge_classes : bool, default=True
        Whether each sweep ends with greedy class-merge moves: two classes
        are merged whenever that raises the joint probability
        ``log p(X, segmentation)`` (GP evidence of the class data, length
        prior, Dirichlet-multinomial start, transition and end counts). Gibbs
        sampling alone rarely merges two classes that model the same motion,
        since the fixed GP noise gives no reward for fewer classes; the GP
        evidence does. Without the moves, `n_classes` is close to the number
        of classes used rather than a bound on it.
    split_classes : bool, default=True
        Whether the move rounds (with `merge_classes`) also try split moves:
        a class in use becomes two (its segments parted by a 2-means of their
        curves, or every segment cut in two where its head and tail fit best)
        while another pair of classes pools, or into an empty class. Taken
        only when the joint ``log p(X, segmentation)`` rises, like the
        merges. They leave the mode where two motions share one class (or
        one segment) while a third takes two classes, which merges and shifts
        cannot; they cost about 10-40% more fit time on small fits (see the
        user guide, "How many classes").
    merge_adjacent : bool, default=True
        Whether `segments_` merges neighbouring segments of the same class
        (the paper's post-processing, section VI-D). Labels are unaffected.
    smoothing : float, "auto" or None, default="auto"
        Cut-off in Hz of a zero-phase low-pass filter (4th-order Butterworth,
        run forward and backward, as :class:`~sksew.preprocessing.LowPassFilter`)
        applied to every channel before the features are built; needs the rate.
        At 120 Hz the frame-to-frame differences of raw marker positions are
        mostly measurement noise (1 mm of noise gives about 0.17 m/s of
        apparent speed per coordinate); after the filter the velocity outputs
        are small where the hands stop and large where they move, as Eq. 2
        intends. ``"auto"`` means 6 Hz (the usual cut-off for human-motion
        marker data) when the lengths are durations, and no filter when they
        are frames; ``None`` uses the trials as given.
    boundary_window : int, str or "auto", default="auto"
        Half-width, in frames or as a duration (``"0.75s"``), of the window in
        which every boundary between two classes in `labels_`, `segments_`,
        :meth:`predict` and :meth:`predict_segments` is moved, after the
        Viterbi segmentation, to the frame where the hands stand stillest (see
        Notes); ``0`` keeps the Viterbi boundaries. ``"auto"`` means 0.75 s
        (how far the model's cuts may miss the stop between two motions) when
        the lengths are durations, and 0 when they are frames. Segments keep
        at most `max_length` frames and at least `min_length` (except one
        merged with a neighbour of its own class); classes are unchanged.
    interpolate_gaps : bool, default=False
        Whether NaN frames (occluded markers) are filled by linear
        interpolation along each channel, with a warning counting them.
        ``False`` raises an error naming the trial and frame.
    n_jobs : int, default=None
        Number of restarts run in parallel through joblib. ``None`` means 1
        unless in a :obj:`joblib.parallel_backend` context; ``-1`` means all
        processors.
    random_state : int, RandomState instance or None, default=None
        Seeds the restarts. Pass an int for reproducible output across calls.
    verbose : int, default=0
        Print one line per sweep (log-likelihood, segments, changed frames,
        time) when positive.

    Attributes
    ----------
    labels_ : list of ndarray of shape (n_frames_i,)
        Class of every frame of every training trial: the most probable
        (Viterbi) segmentation of the training trials under the final model,
        i.e. the class GPs and tables learnt from the last Gibbs sample of the
        best restart. Equal to ``predict(X)`` on the training trials.
    segments_ : pandas.DataFrame
        One row per segment with columns ``trial, start, stop, class,
        log_likelihood``: trial index, first frame, frame after the last,
        class, and the emission log-likelihood of the segment under the final
        model; the segments of `labels_`. When the rate is known, also
        ``start_time`` and ``stop_time``: seconds from the trial's first frame
        (:func:`sksew.io.labels_to_frame` puts labels on the recording's own
        time axis).
    transition_matrix_ : ndarray of shape (n_classes, n_classes)
        ``p(c | c')`` at ``[c', c]``, from smoothed transition counts.
    start_probability_ : ndarray of shape (n_classes,)
        Probability of each class for the first segment of a trial.
    end_probability_ : ndarray of shape (n_classes,)
        Probability of each class for the last segment of a trial.
    class_means_ : ndarray of shape (n_classes, max_length_, n_channels)
        GP posterior mean of each class at each within-segment index, in the
        units of the input (the motion primitives).
    class_stds_ : ndarray of shape (n_classes, max_length_, n_channels)
        Predictive standard deviation of a frame of each class at each index,
        in the units of the input.
    class_counts_ : ndarray of shape (n_classes, max_length_)
        Number of training frames of each class at each index.
    n_classes_used_ : int
        Number of classes with training frames in the final model (at most
        `n_classes`). The others are empty: their start, transition and end
        probabilities are 0, so :meth:`predict` and :meth:`score` never
        enter them, and their `class_means_` and `class_stds_` are the GP
        prior's.
    beta_ : float
        Noise precision of the final model: `beta` (resolved), or the learnt
        value when ``beta="auto"``.
    fs_ : float or None
        Sampling rate of the training trials in Hz (``None`` when unknown).
    min_length_, max_length_ : int
        `min_length` and `max_length` in frames.
    mean_length_ : float
        Mean of the length prior in frames.
    length_cv_ : float or None
        Coefficient of variation of the gamma length prior (``None``: the
        Poisson prior in frames).
    boundary_window_ : int
        Half-width of the boundary refinement in frames.
    smoothing_ : float or None
        Cut-off of the smoothing filter in Hz (``None``: no filter).
    log_likelihood_ : ndarray of shape (n_iter,)
        Per sweep of the best restart, the joint log probability
        ``log p(X, segmentation)`` of the standardised features and the
        sampled segmentation: GP evidence of every class's frames, length
        prior of every segment, and Dirichlet-multinomial probability of the
        start, transition and end counts. With coarse-to-fine
        (``coarse_factor_ > 1``), the coarse sweeps' values (of the block
        means) followed by one value per full-rate refinement pass.
    n_iter_ : int
        Number of sweeps run by the best restart (with coarse-to-fine, its
        coarse sweeps plus the full-rate passes).
    coarse_factor_ : int
        Frames per coarse frame used by the restarts (1: the input rate).
    n_channels_in_ : int
        Number of channels per frame seen during :term:`fit`.
    n_features_in_ : int
        Number of frames per trial, only when fitted on a 2-D array.

    See Also
    --------
    sksew.preprocessing.PlanarProjector : Project markers to the horizontal plane.
    sksew.metrics : Segmentation scores against reference labels.

    Notes
    -----
    **Model.** Class ``c`` is a GP over the within-segment index
    ``i = 0..K-1`` with one independent output per feature and noise
    precision `beta`; the emission of a segment is the product of the
    Gaussian predictive densities of its frames. Because every frame at index
    ``i`` has the same kernel row, the exact posterior follows from the count
    ``n_i`` and the mean of the class's frames at each index, observed with
    noise variance ``(1 / beta) / n_i``: an ``O(K^3)`` solve per class,
    whatever the amount of data. Segment lengths have a gamma prior with
    mean `mean_length` and coefficient of variation `length_cv` (or the
    original work's Poisson prior in frames), truncated to
    ``[min_length, max_length]``;
    transitions are ``p(c | c') = (N_c'c + eps) / (N_c' + C eps)`` with
    ``eps = 0.1`` (the row-normalised Eq. 3), and the first and last classes
    of a trial have tables of the same form.

    **Eq. 2.** The paper writes the emission as ``prod_i p(a_i | s_i, X_c)``
    with ``a_i = s_{i+1} - s_i``. We read it as: the velocity ``a_i`` is an
    extra output of the class GP next to the position ``s_i``, both as
    functions of the within-segment index. With `use_velocity` each frame's
    features are its standardised position and its standardised velocity
    times `velocity_scale`; the last frame of a trial repeats the velocity of
    the frame before it.

    **Boundary refinement.** Eq. 2 makes segment points fall where the
    velocity ``s_{i+1} - s_i`` vanishes: a motion ends where the hands stop.
    The GP templates are aligned at the start of their segments and
    durations vary between repetitions, so the most probable segmentation
    may cut a motion during its slow end. With `boundary_window` ``w``
    each boundary is moved to the frame ``t`` within ``w`` frames that
    minimises ``|| mean(x[t:t+h]) - mean(x[t-h:t]) ||`` over the
    (smoothed) positions ``x`` in input units, ``h = max(1, w // 3)``:
    the middle of the nearby stretch in which the hands stand still
    longest. Only boundaries between two classes move, in order; each keeps
    the two segments it separates within the length bounds (a segment
    merged with a neighbour of its own class may become shorter than
    `min_length`). The Gibbs sampler, :meth:`score` and the classes are
    unaffected.

    **Data scaling.** Every input channel is standardised (zero mean, unit
    variance over all training frames) inside the estimator, so the
    original work's `theta` and `beta`, chosen for data of about unit range,
    apply. The fitted primitives `class_means_` and `class_stds_` are given
    back in input units.

    **Inference.** Each restart starts from a random segmentation drawn from
    the length prior with uniform random classes. A sweep visits the blocks
    (groups of whole trials, or stretches of long trials, see
    `block_length`) in random order: it removes the block's segments from the
    class statistics and the transition counts, refits the class GPs and
    tables, forward-filters the block in log space (log-sum-exp over lengths,
    then over classes) and samples its segments back from the last frame.
    With `merge_classes`, sweeps 1, 2, 4, 8, ... and the last end with greedy
    moves that rename one class to another and/or move the starts of its
    segments by up to 2 frames while that raises the joint probability. The
    kept restart's last sample defines the final model (GPs and tables);
    `labels_` is its Viterbi segmentation of the training trials. ``score``
    runs the forward filter with the final model, ``predict`` its
    max-product (Viterbi) version.

    **How many classes.** `n_classes` is an upper bound. The class moves
    maximise ``log p(X, segmentation)``, which prices every class in use
    twice: the GP evidence of a class's frames (its marginal likelihood)
    pays an Occam factor for every extra GP, and the start, transition and
    end counts have a symmetric Dirichlet(``eps = 0.1``) prior, integrated
    out (Dirichlet-multinomial): a sparse prior under which every distinct
    transition into a class costs about ``log(0.1)``. Two classes that model
    the same motion therefore score higher merged, and a merge renames one
    to the other, leaving it empty. The moves are scored incrementally, from
    the statistics of the classes they change; a round costs ``O(L)`` GP
    solves for ``L`` classes in use after the first. An empty class gets
    probability 0 in the final model (`n_classes_used_`), so its GP prior
    never explains a frame of new data.

    **Complexity.** One sweep costs ``O(T K C D)`` for the forward pass and
    ``O(S K^2 C D)`` for backward sampling (T frames, S segments, D
    features), about twice the forward pass when segments last about K/2
    frames, plus ``O(C K^3)`` per block for the GPs. Memory is
    ``O(T C + K^2 C)``: no ``(T, K, C)`` table is stored. Measured timings
    are in the user guide (``docs/segmentation.rst``).

    References
    ----------
    .. [1] T. Nakamura, T. Nagai, D. Mochihashi, I. Kobayashi, H. Asoh and
       M. Kaneko, "Segmenting continuous motions with hidden semi-Markov
       models and Gaussian processes", Frontiers in Neurorobotics, 11:67,
       2017.
    .. [2] The sewing paper, section V-A: "Data segmentation and clustering".

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.segmentation import GPHSMMSegmenter
    >>> rng = np.random.default_rng(0)
    >>> units = np.array([[0, 0, 0, 0, 0, 0, 0], [0, 1, 1, 1, 1, 1, 0]], float)
    >>> X = [units[rng.integers(0, 2, 12)].ravel() + 0.02 * rng.normal(size=84)
    ...      for _ in range(3)]
    >>> seg = GPHSMMSegmenter(3, min_length=5, max_length=9, mean_length=7,
    ...                       use_velocity=False, random_state=0).fit(X)
    >>> [lab.shape for lab in seg.labels_]
    [(84,), (84,), (84,)]
    >>> list(seg.segments_.columns)
    ['trial', 'start', 'stop', 'class', 'log_likelihood']
    """

    _parameter_constraints: dict = {
        "n_classes": [Interval(Integral, 1, None, closed="left")],
        "fs": [Interval(Real, 0, None, closed="neither"), None],
        "min_length": [Interval(Integral, 1, None, closed="left"), *DURATION_TYPES],
        "max_length": [Interval(Integral, 1, None, closed="left"), *DURATION_TYPES],
        "mean_length": [
            Interval(Real, 0, None, closed="neither"),
            *DURATION_TYPES,
            None,
        ],
        "length_cv": [
            Interval(Real, 0, None, closed="neither"),
            StrOptions({"poisson"}),
        ],
        "use_velocity": ["boolean"],
        "velocity_scale": [Interval(Real, 0, 1e6, closed="both")],
        "theta": ["array-like"],
        "beta": [Interval(Real, 0, None, closed="neither"), StrOptions({"auto"}), None],
        "variance_as_std": ["boolean"],
        "max_iter": [Interval(Integral, 1, None, closed="left")],
        "tol": [Interval(Real, 0, 1, closed="both")],
        "n_init": [Interval(Integral, 1, None, closed="left"), None],
        "coarse_factor": [
            Interval(Integral, 1, None, closed="left"),
            StrOptions({"auto"}),
        ],
        "block_length": [
            Interval(Integral, 1, None, closed="left"),
            *DURATION_TYPES,
            None,
        ],
        "merge_classes": ["boolean"],
        "split_classes": ["boolean"],
        "merge_adjacent": ["boolean"],
        "smoothing": [
            Interval(Real, 0, None, closed="neither"),
            StrOptions({"auto"}),
            None,
        ],
        "boundary_window": [
            Interval(Integral, 0, None, closed="left"),
            *DURATION_TYPES,
        ],
        "interpolate_gaps": ["boolean"],
        "n_jobs": [Integral, None],
        "random_state": ["random_state"],
        "verbose": ["verbose"],
    }

    def __init__(
        self,
        n_classes=5,
        *,
        fs=None,
        min_length=3,
        max_length=20,
        mean_length=None,
        length_cv="poisson",
        use_velocity=True,
        velocity_scale=1.0,
        theta=(1.0, 1.0, 0.0, 16.0),
        beta=None,
        variance_as_std=False,
        max_iter=20,
        tol=1e-3,
        n_init=None,
        coarse_factor="auto",
        block_length=None,
        merge_classes=True,
        split_classes=True,
        merge_adjacent=True,
        smoothing="auto",
        boundary_window="auto",
        interpolate_gaps=False,
        n_jobs=None,
        random_state=None,
        verbose=0,
    ):
        self.n_classes = n_classes
        self.fs = fs
        self.min_length = min_length
        self.max_length = max_length
        self.mean_length = mean_length
        self.length_cv = length_cv
        self.use_velocity = use_velocity
        self.velocity_scale = velocity_scale
        self.theta = theta
        self.beta = beta
        self.variance_as_std = variance_as_std
        self.max_iter = max_iter
        self.tol = tol
        self.n_init = n_init
        self.coarse_factor = coarse_factor
        self.block_length = block_length
        self.merge_classes = merge_classes
        self.split_classes = split_classes
        self.merge_adjacent = merge_adjacent
        self.smoothing = smoothing
        self.boundary_window = boundary_window
        self.interpolate_gaps = interpolate_gaps
        self.n_jobs = n_jobs
        self.random_state = random_state
        self.verbose = verbose

    # -- validation helpers ---------------------------------------------------
    def _check_theta(self):
        theta = np.asarray(self.theta, dtype=np.float64).reshape(-1)
        if theta.shape != (4,) or not np.isfinite(theta).all() or (theta < 0).any():
            raise ValueError(
                "theta must hold 4 finite non-negative numbers (theta0, theta1, "
                f"theta2, theta3); got {self.theta!r}."
            )
        return theta

    def _resolve_settings(self, carried_fs):
        """Turn every duration into frames and every "auto" into a value.

        Sets `fs_`, `min_length_`, `max_length_`, `mean_length_`, `length_cv_`,
        `boundary_window_`, `smoothing_` and the private `_beta` and
        `_block_length`. Lengths given as durations mean motion capture: the
        "auto" settings are then those of the settings guide.
        """
        who = "GPHSMMSegmenter"
        timed = any(
            is_duration(v) for v in (self.min_length, self.max_length, self.mean_length)
        )
        needed = (
            "its lengths are durations"
            if timed
            else "smoothing is in Hz"
            if isinstance(self.smoothing, Real)
            else "boundary_window is a duration"
            if is_duration(self.boundary_window) and self.boundary_window != "auto"
            else "block_length is a duration"
            if is_duration(self.block_length)
            else False
        )
        fs = resolve_rate(self.fs, carried_fs, who=who, needed=needed)
        min_length = duration_frames(self.min_length, fs, "min_length", who=who, low=1)
        max_length = duration_frames(self.max_length, fs, "max_length", who=who, low=1)
        if max_length < min_length:
            raise ValueError(
                f"max_length must be at least min_length={self.min_length!r} "
                f"({min_length} frames); got max_length={self.max_length!r} "
                f"({max_length} frames). Raise max_length or lower min_length."
            )
        mean_length = duration_frames(
            self.mean_length, fs, "mean_length", who=who, integral=False
        )
        if mean_length is None:
            mean_length = 0.5 * (min_length + max_length)
        if self.smoothing == "auto":
            smoothing = (
                _AUTO_SMOOTHING if timed and fs > _AUTO_SMOOTHING / 0.4 else None
            )
        else:
            smoothing = None if self.smoothing is None else float(self.smoothing)
        if smoothing is not None and not smoothing < fs / 2:
            raise ValueError(
                f"smoothing must be below the Nyquist frequency fs/2={fs / 2:g} Hz; "
                f"got smoothing={self.smoothing!r}."
            )
        if self.boundary_window == "auto":
            boundary_window = int(round(_AUTO_WINDOW * fs)) if timed else 0
        else:
            boundary_window = duration_frames(
                self.boundary_window, fs, "boundary_window", who=who
            )
        if self.beta is None:
            beta = 1.0 if timed else 10.0
        else:
            beta = self.beta if isinstance(self.beta, str) else float(self.beta)
        self.fs_ = fs
        self.min_length_ = min_length
        self.max_length_ = max_length
        self.mean_length_ = float(mean_length)
        if self.length_cv == "poisson":
            self.length_cv_ = None
        else:
            self.length_cv_ = float(self.length_cv)
        self.boundary_window_ = boundary_window
        self.smoothing_ = smoothing
        self._beta = beta
        if self.n_init is None:
            self._n_init = _AUTO_N_INIT_TIMED if timed else _AUTO_N_INIT
        else:
            self._n_init = int(self.n_init)
        if self.coarse_factor == "auto":
            # Measured as accurate as the input rate only on motion capture.
            self._coarse_factor = (
                auto_coarse_factor(min_length, max_length) if timed else 1
            )
        else:
            self._coarse_factor = int(self.coarse_factor)
        self._block_length = duration_frames(
            self.block_length, fs, "block_length", who=who, low=1
        )

    def _check_input(self, X, reset):
        trials, form = check_trials(
            self,
            X,
            reset=reset,
            allow_nan=True,
            usable_frames=self.min_length_,
            return_form=True,
        )
        if not reset:
            resolve_rate(
                self.fs, form.fs, self.fs_, who="GPHSMMSegmenter", needed=False
            )
        n_bad = np.array([int(np.isnan(t).any(axis=1).sum()) for t in trials])
        if not n_bad.any():
            return trials, form
        first = int(np.flatnonzero(n_bad)[0])
        if not self.interpolate_gaps:
            frame = int(np.flatnonzero(np.isnan(trials[first]).any(axis=1))[0])
            raise ValueError(
                f"Trial {first} contains NaN at frame {frame} ({n_bad[first]} "
                f"frame(s) in that trial, {n_bad.sum()} in all). "
                "GPHSMMSegmenter needs complete frames: put a "
                "sksew.preprocessing.GapFiller before it (or pass "
                "interpolate_gaps=True to fill the gaps linearly), or cut the trial "
                "(a GapFiller with max_gap leaves longer gaps NaN; its "
                "long_gaps='split' cuts the trials there)."
            )
        filled, gaps = interpolate_gaps(trials)
        if not gaps["filled"].all():
            k = int(np.flatnonzero(~gaps["filled"])[0])
            raise ValueError(
                f"Trial {gaps['trial'][k]} channel {gaps['channel'][k]} is NaN in "
                "every frame; gap filling needs at least one value per channel. "
                "Drop the trial or the channel."
            )
        warn_once(
            self,
            "gaps",
            f"Filled {n_bad.sum()} frame(s) with missing values in "
            f"{np.count_nonzero(n_bad)} trial(s) by linear interpolation "
            f"(first: trial {first}).",
        )
        return filled, form

    def _prepare(self, trials):
        """Input trials after the optional low-pass `smoothing`."""
        if self.smoothing_ is None:
            return trials
        return [_low_pass(trial, self.smoothing_ / self.fs_) for trial in trials]

    def _map_segments(self, features, bounds):
        """Viterbi segments of every trial, boundaries refined if asked."""
        segs = [self._viterbi(Y, b) for Y, b in zip(features, bounds)]
        if self.boundary_window_:
            n_ch = self.n_channels_in_
            segs = [
                refine_boundaries(
                    seg, Y[:, :n_ch] * self._scale, b, self.boundary_window_
                )
                for seg, Y, b in zip(segs, features, bounds)
            ]
        return segs

    def _features(self, trials):
        """Standardised positions, plus scaled velocities."""
        out = []
        for i, trial in enumerate(trials):
            z = (trial - self._center) / self._scale
            far = np.abs(z)
            if far.max() > _MAX_STANDARD_UNITS:
                frame, channel = np.unravel_index(int(np.argmax(far)), far.shape)
                raise ValueError(
                    f"Trial {i} lies {far.max():.3g} training standard deviations "
                    f"from the training mean (frame {frame}, channel {channel}); so "
                    "far from every class the model's densities underflow. Check "
                    "the units of X against the training data, or fit on data "
                    "like these."
                )
            if self.use_velocity:
                vel = np.zeros_like(z)
                if z.shape[0] > 1:
                    vel[:-1] = z[1:] - z[:-1]
                    vel[-1] = vel[-2]
                z = np.hstack([z, vel * self._velocity_factor])
            out.append(np.ascontiguousarray(z))
        return out

    def _fit_scaling(self, trials):
        allx = np.concatenate(trials, axis=0)
        self._center = allx.mean(axis=0)
        scale = _spread(allx - self._center)
        self._scale = np.where(scale > 0, scale, 1.0)
        if self.use_velocity:
            vels = np.concatenate(
                [np.diff((t - self._center) / self._scale, axis=0) for t in trials]
            )
            vstd = (
                _spread(vels - vels.mean(axis=0))
                if len(vels)
                else np.ones(allx.shape[1])
            )
            self._velocity_factor = self.velocity_scale / np.where(vstd > 0, vstd, 1.0)

    def _bounds(self, trials):
        """Per-trial length bounds; warns/raises on odd lengths."""
        min_length, max_length = self.min_length_, self.max_length_
        log_len = length_log_prior(
            min_length, max_length, self.mean_length_, self.length_cv_
        )
        bounds = []
        short = []
        for i, trial in enumerate(trials):
            n = trial.shape[0]
            if n < min_length:
                short.append(i)
                table = np.full(max_length + 1, -np.inf)
                table[n] = 0.0
                bounds.append(LengthBounds(n, n, table))
                continue
            if -(-n // max_length) > n // min_length:
                raise ValueError(
                    f"Trial {i} has {n} frames, which cannot be split into "
                    f"segments of min_length={min_length} to "
                    f"max_length={max_length} frames. Widen the range "
                    "(max_length >= 2 * min_length - 1 fits every trial)."
                )
            bounds.append(LengthBounds(min_length, max_length, log_len))
        if short:
            i = short[0]
            warn_once(
                self,
                "short",
                f"{len(short)} trial(s) are shorter than min_length="
                f"{self.min_length!r} ({min_length} frames; first: trial {i} with "
                f"{trials[i].shape[0]} frames); each is treated as a single "
                "segment. Lower min_length or drop these trials.",
            )
        return bounds

    def _model_tables(self):
        with np.errstate(divide="ignore"):  # log(0) = -inf: an empty class
            return (
                self._gp_means,
                self._gp_inv_var,
                self._gp_log_norm,
                np.log(self.start_probability_),
                np.log(self.end_probability_),
                np.log(self.transition_matrix_),
            )

    # -- public API -----------------------------------------------------------
    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Segment the training trials and learn the motion classes.

        Parameters
        ----------
        X : trial collection
            List of (n_frames_i, n_channels) arrays, list of 1-D arrays, 3-D
            NaN-padded array, or (n_trials, n_frames) array of univariate
            trials.
        y : None
            Ignored.

        Returns
        -------
        self : object
            Fitted estimator.
        """
        theta = self._check_theta()
        reset_warned(self)
        self._resolve_settings(carried_rate(X))
        trials, _ = self._check_input(X, reset=True)
        trials = self._prepare(trials)
        self._fit_scaling(trials)
        features = self._features(trials)
        bounds = self._bounds(trials)
        n_total = sum(t.shape[0] for t in trials)
        max_segments = sum(t.shape[0] // b[0] for t, b in zip(trials, bounds))
        if max_segments < self.n_classes:
            warn(
                f"X holds {n_total} frame(s), room for at most {max_segments} "
                f"segment(s) of min_length={self.min_length_} frames, fewer than "
                f"n_classes={self.n_classes}; some classes must stay empty. Lower "
                "n_classes or min_length, or give more data."
            )
        block_length = (
            n_total // 4 if self._block_length is None else self._block_length
        )
        settings = SamplerSettings(
            n_classes=self.n_classes,
            min_length=self.min_length_,
            max_length=self.max_length_,
            mean_length=self.mean_length_,
            theta=theta,
            block_length=max(block_length, 2 * self.max_length_),
            beta=None if isinstance(self._beta, str) else self._beta,
            variance_as_std=bool(self.variance_as_std),
            max_iter=self.max_iter,
            tol=float(self.tol),
            merge_classes=bool(self.merge_classes),
            length_cv=self.length_cv_,
            split_classes=bool(self.split_classes),
        )
        rng = check_random_state(self.random_state)
        seeds = rng.randint(np.iinfo(np.int32).max, size=self._n_init)
        best, self.coarse_factor_ = fit_chains(
            features,
            bounds,
            settings,
            seeds,
            self._coarse_factor,
            self.n_jobs,
            self.verbose,
        )
        self.beta_ = best.beta
        if not best.converged:
            rise = np.diff(best.log_likelihood[-2:])
            warn(
                f"The best restart did not settle in max_iter={self.max_iter} "
                f"sweeps: {best.changed:.2%} of the frames changed class in its "
                f"last sweep (tol={self.tol}), and its joint log probability "
                f"{'still rose' if rise.size and rise[0] > 0 else 'still moved'} "
                "(see log_likelihood_); raise max_iter for a more settled "
                "segmentation.",
                ConvergenceWarning,
            )
        self._set_model(features, best.segments, theta)
        self.log_likelihood_ = best.log_likelihood
        self.n_iter_ = len(best.log_likelihood)
        map_segs = self._map_segments(features, bounds)
        self.labels_ = [seg.labels() for seg in map_segs]
        # Unmerged segments of every training trial, for _unit_segments.
        self._train_segments = map_segs
        self._segments = self._segment_table(features, map_segs)
        return self

    def _set_model(self, features, segs, theta):
        n_classes, n_index = self.n_classes, self.max_length_
        n_features = features[0].shape[1]
        counts = np.zeros((n_classes, n_index))
        sums = np.zeros((n_classes, n_index, n_features))
        trans = np.zeros((n_classes, n_classes))
        start = np.zeros(n_classes)
        end = np.zeros(n_classes)
        for Y, (starts, lengths, classes) in zip(features, segs):
            cnt, sm, _ = segment_statistics(
                Y, starts, lengths, classes, n_classes, n_index
            )
            counts += cnt
            sums += sm
            np.add.at(trans, (classes[:-1], classes[1:]), 1.0)
            start[classes[0]] += 1.0
            end[classes[-1]] += 1.0
        kernel = index_kernel(n_index, theta)
        means, inv_var, log_norm, var = emission_tables(
            counts, sums, kernel, self.beta_, bool(self.variance_as_std)
        )
        self._gp_means = means
        self._gp_inv_var = inv_var
        self._gp_log_norm = log_norm
        # Classes left without frames are never entered (see Notes).
        live = counts.sum(axis=1) > 0
        self.n_classes_used_ = int(np.count_nonzero(live))
        self.transition_matrix_ = np.exp(log_probs(trans, live))
        self.start_probability_ = np.exp(log_probs(start, live))
        self.end_probability_ = np.exp(log_probs(end, live))
        n_ch = self.n_channels_in_
        self.class_means_ = means[:, :, :n_ch] * self._scale + self._center
        self.class_stds_ = np.sqrt(var)[:, :, None] * self._scale
        self.class_counts_ = counts

    def _segment_table(self, features, segs):
        means, inv_var, log_norm = self._gp_means, self._gp_inv_var, self._gp_log_norm
        rows = []
        for trial, (Y, (starts, lengths, classes)) in enumerate(zip(features, segs)):
            ll = segment_log_likelihoods(
                Y, means, inv_var, log_norm, starts, lengths, classes
            )
            stops = starts + lengths
            if self.merge_adjacent and len(classes) > 1:
                new_run = np.r_[True, classes[1:] != classes[:-1]]
                first = np.flatnonzero(new_run)
                last = np.r_[first[1:], len(classes)] - 1
                starts, stops, classes = starts[first], stops[last], classes[first]
                ll = np.add.reduceat(ll, first)
            rows.append(
                (
                    np.full(len(starts), trial, dtype=np.int64),
                    starts,
                    stops,
                    classes,
                    ll,
                )
            )
        # Plain arrays, not a DataFrame, so the fitted model stays loadable
        # with skops.io; segments_ builds the frame on access.
        table = {
            name: np.concatenate([row[j] for row in rows]).astype(dtype)
            for j, (name, dtype) in enumerate(_SEGMENT_COLUMNS.items())
        }
        if self.fs_ is not None:
            table["start_time"] = table["start"] / self.fs_
            table["stop_time"] = table["stop"] / self.fs_
        return table

    @property
    def segments_(self):
        """Return the segments of `labels_` as a table.

        Returns
        -------
        segments : pandas.DataFrame
            Columns ``trial, start, stop, class, log_likelihood``, one row per
            segment, built from arrays so the fitted model stays loadable with
            ``skops.io``.
        """
        check_is_fitted(self)
        return pd.DataFrame(self._segments)

    def fit_predict(self, X, y=None):
        """Fit the model and return the class of every training frame.

        Parameters
        ----------
        X : trial collection
            Training trials, as in :meth:`fit`.
        y : None
            Ignored.

        Returns
        -------
        labels : list of ndarray of shape (n_frames_i,)
            `labels_`; an int array of shape (n_trials, n_frames) when `X` is
            a 2-D array.
        """
        self.fit(X)
        _, form = check_trials(self, X, reset=False, allow_nan=True, return_form=True)
        return restore_labels(self.labels_, form)

    def predict(self, X):
        """Segment trials with the learned classes (exact MAP, Viterbi).

        Parameters
        ----------
        X : trial collection
            Trials with the channels seen in :meth:`fit`.

        Returns
        -------
        labels : list of ndarray of shape (n_frames_i,)
            Class of every frame; an int array of shape (n_trials, n_frames)
            when `X` is a 2-D array.
        """
        check_is_fitted(self)
        segs, _, form = self._segment(X)
        return restore_labels([seg.labels() for seg in segs], form)

    def _segment(self, X):
        trials, form = self._check_input(X, reset=False)
        features = self._features(self._prepare(trials))
        bounds = self._bounds(trials)
        return self._map_segments(features, bounds), features, form

    def _unit_segments(self, X=None):
        """Unmerged segments of every trial, for models built on the units.

        Parameters
        ----------
        X : trial collection, default=None
            Trials to segment with the fitted model; ``None`` gives the
            training trials' segments (those of `labels_`).

        Returns
        -------
        segments : list of Segments
            Starts, lengths and classes of every trial's segments.
        form : TrialForm or None
            The form of `X` (``None`` for the training trials), for
            :func:`~sksew.utils._trials.restore_labels`.
        """
        check_is_fitted(self)
        if X is None:
            return list(self._train_segments), None
        segs, _, form = self._segment(X)
        return segs, form

    def _viterbi(self, Y, bounds):
        segments = viterbi_segments(Y, self._model_tables(), bounds)
        if segments is None:
            raise ValueError(
                f"No segmentation of a trial of {Y.shape[0]} frames has a finite "
                "probability under the fitted model (every emission underflows). "
                "Check the units of X against the training data."
            )
        return segments

    def predict_segments(self, X):
        """Segment trials and return the segments as a table.

        Parameters
        ----------
        X : trial collection
            Trials with the channels seen in :meth:`fit`.

        Returns
        -------
        segments : pandas.DataFrame
            Columns ``trial, start, stop, class, log_likelihood`` as in
            `segments_` (merged when `merge_adjacent` is true).
        """
        check_is_fitted(self)
        segs, features, _ = self._segment(X)
        return pd.DataFrame(self._segment_table(features, segs))

    def score(self, X, y=None):
        """Log marginal likelihood of trials under the fitted model.

        Summed over trials, each computed by forward filtering over all
        segmentations and classes, on the standardised features (positions
        and scaled velocities). Higher is better, so model selection tools
        such as :class:`~sklearn.model_selection.GridSearchCV` can choose
        `n_classes` or the lengths without labels.

        Parameters
        ----------
        X : trial collection
            Trials with the channels seen in :meth:`fit`.
        y : None
            Ignored.

        Returns
        -------
        score : float
            ``sum_i log p(X_i)``.
        """
        check_is_fitted(self)
        trials, _ = self._check_input(X, reset=False)
        features = self._features(self._prepare(trials))
        bounds = self._bounds(trials)
        tables = self._model_tables()
        return float(sum(log_marginal(Y, tables, b) for Y, b in zip(features, bounds)))

    def __sklearn_tags__(self):
        """Estimator tags: NaN is accepted only with `interpolate_gaps`.

        Returns
        -------
        tags : sklearn.utils.Tags
            The tags of a clusterer, with ``input_tags.allow_nan`` set.
        """
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = bool(self.interpolate_gaps)
        return tags
