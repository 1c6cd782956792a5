"""Simulated motion-capture recordings of the paper's sewing task."""

from numbers import Integral, Real

import numpy as np
import pandas as pd
from sklearn.utils import check_random_state

from sksew.datasets._common import _bend, _min_jerk
from sksew.io import from_trials
from sksew.utils._sklearn_compat import IntervalNotBool, validate_params

__all__ = ["SEWING_MARKERS", "make_sewing_session"]

#: Marker names of :func:`make_sewing_session`, in the order of its rows.
SEWING_MARKERS = (
    "left_wrist",
    "left_hand",
    "left_index",
    "left_middle",
    "right_wrist",
    "right_hand",
    "right_index",
    "right_middle",
)

# Scene, in metres, Motive's frame: X right, Y up, Z toward the operator. The
# origin is on the floor below the front edge of the sewing-machine table.
_TABLE_HEIGHT = 0.75
_HAND_HEIGHT = 0.035  # back-of-hand marker above the surface the hand rests on
_RIGHT_HOME = np.array([0.10, _TABLE_HEIGHT + _HAND_HEIGHT, -0.08])
_LEFT_HOME = np.array([-0.12, _TABLE_HEIGHT + _HAND_HEIGHT, -0.08])
_STORAGE_HEIGHT = 0.80  # top of the cloth stack, beside the table
_STORAGE = np.array([0.45, _STORAGE_HEIGHT + _HAND_HEIGHT, 0.02])

# Marker offsets from the back-of-hand marker in the hand's own frame (right
# hand, palm down, fingers pointing away from the operator, -Z). The left hand
# mirrors X.
_RIGHT_OFFSETS = np.array(
    [
        [0.000, -0.010, 0.075],  # wrist
        [0.000, 0.000, 0.000],  # back of hand
        [-0.025, -0.025, -0.100],  # index fingertip
        [0.000, -0.025, -0.110],  # middle fingertip
    ]
)
_LEFT_OFFSETS = _RIGHT_OFFSETS * np.array([-1.0, 1.0, 1.0])


def _rotation(angles):
    """Rotation matrices (n, 3, 3) from yaw, pitch, roll (n, 3) in radians.

    Yaw turns about Y (up), pitch about X, roll about Z; ``R = Ry Rx Rz``.
    """
    cy, sy = np.cos(angles[:, 0]), np.sin(angles[:, 0])
    cp, sp = np.cos(angles[:, 1]), np.sin(angles[:, 1])
    cr, sr = np.cos(angles[:, 2]), np.sin(angles[:, 2])
    one, zero = np.ones_like(cy), np.zeros_like(cy)
    ry = np.stack([cy, zero, sy, zero, one, zero, -sy, zero, cy], -1)
    rx = np.stack([one, zero, zero, zero, cp, -sp, zero, sp, cp], -1)
    rz = np.stack([cr, -sr, zero, sr, cr, zero, zero, zero, one], -1)
    ry, rx, rz = (m.reshape(-1, 3, 3) for m in (ry, rx, rz))
    return ry @ rx @ rz


class _Hand:
    """Pose of one hand as a sum of minimum-jerk moves (no loop over frames).

    Parameters
    ----------
    t : ndarray of shape (n_frames,)
        Frame times in s.
    position : array-like of shape (3,)
        Back-of-hand position in m at the start.
    """

    def __init__(self, t, position):
        self.t = t
        self.pos = np.tile(np.asarray(position, dtype=np.float64), (len(t), 1))
        self.ang = np.zeros((len(t), 3))
        self.end = np.asarray(position, dtype=np.float64).copy()
        self.end_ang = np.zeros(3)

    def move(self, start, duration, target, *, via=None, angles=None):
        """Add a reach from the current end pose to ``target``.

        Parameters
        ----------
        start : float
            Start time of the move in s.
        duration : float
            Duration of the move in s.
        target : array-like of shape (3,)
            Back-of-hand position in m at the end of the move.
        via : array-like of shape (3,), default=None
            Offset in m of the path at mid-move from the straight line.
        angles : array-like of shape (3,), default=None
            Yaw, pitch and roll in radians at the end of the move; ``None``
            keeps the hand's orientation.
        """
        tau = ((self.t - start) / duration)[:, None]
        delta = np.asarray(target, dtype=np.float64) - self.end
        self.pos += delta * _min_jerk(tau)
        if via is not None:
            self.pos += np.asarray(via, dtype=np.float64) * _bend(tau)
        self.end = self.end + delta
        if angles is not None:
            d_ang = np.asarray(angles, dtype=np.float64) - self.end_ang
            self.ang += d_ang * _min_jerk(tau)
            self.end_ang = self.end_ang + d_ang


def _simulate_task(fs, rng):
    """Simulate one task repetition: back-of-hand poses and motion boundaries."""
    deg = np.pi / 180.0
    # Phase durations in s.
    lead = rng.uniform(0.10, 0.30)  # still at the table before Motion 1
    d1 = rng.uniform(0.8, 1.5)  # reach to the storage
    grasp = rng.uniform(0.25, 0.50)  # pause while picking a part
    d2 = rng.uniform(0.8, 1.5)  # carry to the table
    place = rng.uniform(0.15, 0.40)  # pause after laying it down
    d3 = rng.uniform(1.5, 3.0)  # adjusting and feeding
    n_frames = int(round((lead + d1 + grasp + d2 + place + d3) * fs))
    t = np.arange(n_frames) / fs

    jitter = np.array([1.0, 0.2, 1.0])
    right0 = _RIGHT_HOME + rng.normal(0.0, 0.015, 3) * jitter
    left0 = _LEFT_HOME + rng.normal(0.0, 0.015, 3) * jitter
    right = _Hand(t, right0)
    left = _Hand(t, left0)
    right.ang[:] = right.end_ang = rng.normal(0.0, 3.0, 3) * deg
    left.ang[:] = left.end_ang = rng.normal(0.0, 3.0, 3) * deg

    # Motion 1: the dominant (right) hand reaches over to the cloth storage; the
    # left hand shifts part of the way towards it to take a corner later.
    t1 = lead
    pick = _STORAGE + rng.normal(0.0, 0.02, 3) * jitter
    via1 = np.array([0.0, rng.uniform(0.04, 0.10), rng.uniform(-0.05, 0.05)])
    right.move(
        t1,
        d1,
        pick,
        via=via1,
        angles=np.array([rng.uniform(-25, -10), rng.uniform(-12, -4), 0.0]) * deg
        + rng.normal(0.0, 2.0, 3) * deg,
    )
    share = rng.uniform(0.15, 0.35)
    l_delay = rng.uniform(0.0, 0.15) * d1
    l_dur = rng.uniform(0.6, 0.85) * d1
    left.move(
        t1 + l_delay,
        l_dur,
        left0 + share * (pick - right0) * np.array([1.0, 0.3, 1.0]),
        via=np.array([0.0, rng.uniform(0.01, 0.03), 0.0]),
        angles=rng.normal(0.0, 4.0, 3) * deg,
    )

    # Motion 2: both hands carry the part to the table.
    t2 = t1 + d1 + grasp
    right1 = _RIGHT_HOME + rng.normal(0.0, 0.015, 3) * jitter
    left1 = _LEFT_HOME + rng.normal(0.0, 0.015, 3) * jitter
    via2 = np.array([0.0, rng.uniform(0.03, 0.08), rng.uniform(-0.05, 0.05)])
    right.move(t2, d2, right1, via=via2, angles=rng.normal(0.0, 3.0, 3) * deg)
    l_delay = rng.uniform(0.0, 0.15) * d2
    l_dur = rng.uniform(0.7, 0.85) * d2
    left.move(
        t2 + l_delay,
        l_dur,
        left1,
        via=np.array([0.0, rng.uniform(0.01, 0.04), 0.0]),
        angles=rng.normal(0.0, 3.0, 3) * deg,
    )

    # Motion 3: small adjusting and feeding pushes of the cloth towards the
    # needle (-Z), both hands together, separated by short holds.
    t3 = t2 + d2 + place
    n_push = rng.randint(3, 6)
    busy = d3 - rng.uniform(0.10, 0.25)
    weights = rng.uniform(0.6, 1.4, n_push)
    gaps = rng.uniform(0.05, 0.15, n_push)
    durs = (busy - gaps.sum()) * weights / weights.sum()
    start = t3
    for k in range(n_push):
        step = np.array(
            [rng.normal(0.0, 0.004), rng.normal(0.0, 0.0015), -rng.uniform(0.005, 0.03)]
        )
        for hand in (right, left):
            hand.move(
                start,
                durs[k],
                hand.end + step + rng.normal(0.0, 0.002, 3) * jitter,
                angles=hand.end_ang + rng.normal(0.0, 1.5, 3) * deg,
            )
        start += durs[k] + gaps[k]

    b1 = int(round((t1 + d1 + 0.5 * grasp) * fs))
    b2 = int(round((t2 + d2 + 0.5 * place) * fs))
    return right, left, n_frames, (b1, b2)


def _markers(hand, offsets):
    """World positions (n_frames, 4, 3) of wrist, hand, index, middle markers."""
    rot = _rotation(hand.ang)
    return hand.pos[:, None, :] + np.einsum("nij,mj->nmi", rot, offsets)


def _occlusion_mask(n_frames, n_markers, rate, fs, rng):
    """Boolean mask of occluded (frame, marker): gaps of 3 frames to 0.2 s."""
    starts = rng.random_sample((n_frames, n_markers)) < rate
    max_len = max(3, int(round(0.2 * fs)))
    lengths = rng.randint(3, max_len + 1, size=(n_frames, n_markers))
    frame, marker = np.nonzero(starts)
    stop = np.minimum(frame + lengths[frame, marker], n_frames)
    edges = np.zeros((n_frames + 1, n_markers), dtype=np.int64)
    np.add.at(edges, (frame, marker), 1)
    np.add.at(edges, (stop, marker), -1)
    return np.cumsum(edges[:-1], axis=0) > 0


@validate_params(
    {
        "n_tasks": [IntervalNotBool(Integral, 1, None, closed="left")],
        "fs": [IntervalNotBool(Real, 10, None, closed="left")],
        "noise": [IntervalNotBool(Real, 0, None, closed="left")],
        "occlusion_rate": [IntervalNotBool(Real, 0, 0.1, closed="both")],
    },
    prefer_skip_nested_validation=True,
)
def make_sewing_session(
    n_tasks=5,
    *,
    fs=120.0,
    noise=0.001,
    occlusion_rate=0.002,
    random_state=None,
):
    """Simulate motion capture of an operator repeating the sewing task.

    One trial per repetition of the simulated sewing task of section VI-D of
    [1]_: Motion 1 (the hands go from the sewing-machine table to the cloth
    storage and pick a part), Motion 2 (carry it to the table), Motion 3
    (adjust its position and feed it to the machine, hands nearly still).
    Eight markers are recorded as by an OptiTrack V120:Trio in Motive: wrist,
    back of hand, index and middle fingertip of both hands.

    Parameters
    ----------
    n_tasks : int, default=5
        Number of task repetitions (trials); the paper records 5.
    fs : float, default=120.0
        Frame rate in Hz (the V120:Trio records at 120 Hz); at least 10 Hz.
    noise : float, default=0.001
        Standard deviation in m of the Gaussian measurement noise added to
        every coordinate (the V120:Trio is accurate to about 1 mm).
    occlusion_rate : float, default=0.002
        Probability, per marker and frame, that an occlusion gap starts there,
        in [0, 0.1]. Gaps last 3 frames to 0.2 s, so about ``occlusion_rate *
        (3 + 0.2 fs) / 2`` of the values end up NaN (2.7 % at the defaults).
    random_state : int, RandomState instance or None, default=None
        Seed of every random draw. Pass an int for identical sessions across
        calls.

    Returns
    -------
    markers : pandas.DataFrame
        Tidy marker frame with columns ``trial, frame, time, marker, x, y, z``:
        ``trial`` 0 to ``n_tasks - 1``, ``frame`` from 0 within each trial,
        ``time = frame / fs`` in s, ``marker`` one of ``left_wrist, left_hand,
        left_index, left_middle, right_wrist, right_hand, right_index,
        right_middle`` (``*_hand`` is the back of the hand), positions in m in
        Motive's frame (X right, Y up, Z toward the operator); occluded values
        are NaN. Rows are ordered by trial, frame, then marker in that order.
        ``markers.attrs`` holds ``fs``, ``length_units`` ("m"), ``up_axis``
        ("y"), ``source``, ``markers``, ``dominant_hand`` ("right") and
        ``table_height`` (m).
    segments : pandas.DataFrame
        Ground truth with columns ``trial, start, stop, motion``: frame
        ranges (``stop`` exclusive) that are contiguous and cover every frame
        of each trial, with ``motion`` 1, 2, 3 in that order.

    Raises
    ------
    ValueError
        If an argument is out of range.
    TypeError
        If an argument has the wrong type.

    See Also
    --------
    sksew.io.to_trials : Turn `markers` into a trial collection.
    make_pickup_trials : Simulated fingertip force trials.

    Notes
    -----
    Generative model of one trial (every duration and position is drawn anew
    per trial, so the trials differ in length and path):

    * Scene: table top at 0.75 m, the right hand resting at (0.10, 0.785,
      -0.08) m and the left at (-0.12, 0.785, -0.08) m (1.5 cm jitter), the
      cloth storage beside the table on the dominant side at (0.45, 0.835,
      0.02) m (2 cm jitter), about 0.36 m from the right hand's rest.
    * Timeline: still for 0.1-0.3 s; Motion 1, a reach of 0.8-1.5 s to the
      storage; a pause of 0.25-0.5 s while picking; Motion 2, a carry of
      0.8-1.5 s back to the table; a pause of 0.15-0.4 s; Motion 3, 1.5-3 s
      of 3 to 5 small pushes (0.5-3 cm towards the needle, a few mm
      sideways) separated by holds of 0.05-0.15 s, then stillness.
    * Every move follows the minimum-jerk profile ``s = 10 u^3 - 15 u^4 +
      6 u^5`` of normalised time ``u`` [2]_ along the straight line, plus
      ``64 u^3 (1 - u)^3`` times a via offset (a lift of 3-10 cm and up to
      5 cm sideways) that bends the path; velocity and acceleration are zero
      at both ends, so the hand stops between moves.
    * The left (non-dominant) hand moves less: 15-35 % of the way towards the
      storage in Motion 1 (within the right hand's reach), back in Motion 2,
      and with the right hand in Motion 3.
    * The wrist and fingertip markers are rigid offsets from the back-of-hand
      marker (wrist 7.5 cm behind, fingertips 10-11 cm ahead and 2.5 cm
      lower), rotated by small yaw, pitch and roll angles (up to about 25
      degrees) that change with each move by the same minimum-jerk profile.
    * Gaussian noise of `noise` m on every coordinate, then occlusion gaps:
      contiguous NaN runs of one marker's x, y, z.

    The ground-truth boundary between two motions is the middle of the pause
    in which the hands stand still between the reaches, so the speed of
    every marker is zero there (up to noise). Motion 1 starts at frame 0 and
    Motion 3 ends at the last frame.

    References
    ----------
    .. [1] Mo, Nakagawa, Nagahama and Yamazaki, "Motion Measurement and
       Segmentation Toward Automated Sewing Operations", sections IV-A and
       VI-D.
    .. [2] T. Flash and N. Hogan, "The coordination of arm movements: an
       experimentally confirmed mathematical model", J. Neurosci. 5(7),
       1688-1703, 1985.

    Examples
    --------
    >>> from sksew.datasets import make_sewing_session
    >>> markers, segments = make_sewing_session(n_tasks=2, random_state=0)
    >>> list(markers.columns)
    ['trial', 'frame', 'time', 'marker', 'x', 'y', 'z']
    >>> markers["marker"].nunique()
    8
    >>> segments["motion"].tolist()
    [1, 2, 3, 1, 2, 3]
    """
    n_tasks, fs = int(n_tasks), float(fs)
    noise, occlusion_rate = float(noise), float(occlusion_rate)
    rng = check_random_state(random_state)

    trials, rows = [], []
    for trial in range(n_tasks):
        right, left, n_frames, (b1, b2) = _simulate_task(fs, rng)
        pos = np.concatenate(
            [_markers(left, _LEFT_OFFSETS), _markers(right, _RIGHT_OFFSETS)], axis=1
        )
        pos += noise * rng.standard_normal(pos.shape)
        mask = _occlusion_mask(n_frames, len(SEWING_MARKERS), occlusion_rate, fs, rng)
        pos[mask] = np.nan
        trials.append(pos.reshape(n_frames, -1))
        rows += [(trial, 0, b1, 1), (trial, b1, b2, 2), (trial, b2, n_frames, 3)]

    markers = from_trials(trials, names=list(SEWING_MARKERS), fs=fs)
    markers.attrs = {
        "fs": fs,
        "length_units": "m",
        "up_axis": "y",
        "source": "sksew.datasets.make_sewing_session",
        "markers": list(SEWING_MARKERS),
        "dominant_hand": "right",
        "table_height": _TABLE_HEIGHT,
    }
    segments = pd.DataFrame(rows, columns=["trial", "start", "stop", "motion"])
    segments = segments.astype("int64")
    return markers, segments
