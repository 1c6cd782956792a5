"""Projection of 3-D marker positions onto the horizontal (table) plane."""

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from sksew.utils._sklearn_compat import StrOptions, _fit_context
from sksew.utils._trials import check_trials, restore_form

__all__ = ["PlanarProjector"]

_AXES = "xyz"
# In-plane axes kept for each vertical axis, in output order.
_KEPT = {"x": (1, 2), "y": (0, 2), "z": (0, 1)}


def _check_triples(n_channels):
    if n_channels % 3 != 0:
        raise ValueError(
            "PlanarProjector needs marker channels as x, y, z triples, marker after "
            f"marker (a multiple of 3 channels); got {n_channels} channel(s)."
        )


def _fit_plane(points):
    """Least-variance plane of ``points`` (n, 3) and a deterministic basis.

    Returns ``components`` (2, 3), ``normal`` (3,), ``mean`` (3,) and the
    singular values of the centred points.
    """
    mean = points.mean(axis=0)
    _, singular, vt = np.linalg.svd(points - mean, full_matrices=False)
    normal = vt[2]
    vertical = int(np.argmax(np.abs(normal)))
    if normal[vertical] < 0:
        normal = -normal
    # In-plane basis: the device's remaining axes, in xyz order, projected onto
    # the plane and made orthonormal (Gram-Schmidt). A level plane thus gives
    # exactly the coordinates of the fixed vertical axis.
    basis = []
    for axis in _KEPT[_AXES[vertical]]:
        vec = np.zeros(3)
        vec[axis] = 1.0
        vec -= np.dot(vec, normal) * normal
        for prev in basis:
            vec -= np.dot(vec, prev) * prev
        basis.append(vec / np.linalg.norm(vec))
    return np.array(basis), normal, mean, singular


class PlanarProjector(TransformerMixin, BaseEstimator, auto_wrap_output_keys=None):
    """Project 3-D marker positions onto the horizontal plane of the table.

    Every marker's ``(x, y, z)`` position becomes 2-D coordinates on the
    horizontal plane, where the hands move between the cloth storage and the
    sewing-machine table [1]_; height is dropped. Channels are x, y, z triples,
    marker after marker, as :func:`sksew.io.to_trials` lays them out, and the
    output has two channels per marker in the same marker order.

    Parameters
    ----------
    vertical_axis : {"y", "z", "fit"}, default="y"
        ``"y"``: the device's y axis points up (Motive's default); the output
        per marker is ``(x, z)``. ``"z"``: z points up; the output is
        ``(x, y)``. ``"fit"``: learn the table plane from the training data
        as the plane of least variance through all finite marker positions
        (singular value decomposition of the centred positions); the output
        is ``(u, v)`` on that plane, see Notes.

    Attributes
    ----------
    components_ : ndarray of shape (2, 3)
        Orthonormal in-plane basis ``(u, v)`` in device coordinates; the
        output per marker is ``position @ components_.T``. For fixed axes the
        rows are unit vectors of the kept axes.
    normal_ : ndarray of shape (3,)
        Unit normal of the plane (the vertical direction).
    mean_ : ndarray of shape (3,)
        Mean finite marker position in metres (``"fit"``), a point on the
        plane; zeros for fixed axes.
    n_markers_ : int
        Number of markers (``n_channels_in_ / 3``).
    n_channels_in_ : int
        Number of channels per frame seen during :term:`fit`.

    See Also
    --------
    sksew.io.to_trials : Builds marker trials from a tidy marker frame.
    sklearn.decomposition.PCA : The same least-variance direction, without
        the table orientation.

    Notes
    -----
    With ``"fit"`` the normal is signed so that its largest component is
    positive (up for a roughly level table). The in-plane axes are the
    device's two other axes, in ``x, y, z`` order, projected onto the plane
    and made orthonormal; on a level table ``"fit"`` therefore gives the same
    coordinates as the fixed axis (``(x, z)`` when y is up). Coordinates are
    the projections of the positions, not centred, so they stay in the
    device's metres.

    ``"fit"`` learns the plane the markers move in most. That is the table
    plane when the motion is mostly parallel to it (on the simulated sewing
    session it is within about 11 degrees of level, because reaches lift the
    hands); for the table itself, fit on frames recorded with the markers
    resting on the table.

    Occlusion is passed through frame by frame: a marker with NaN in any of
    its coordinates in a frame gets NaN in both of its outputs there, and the
    other markers are unaffected. ``"fit"`` ignores such positions. Outputs
    are trial collections, so ``set_output`` is not offered.

    References
    ----------
    .. [1] Y. Mo, Y. Nakagawa, K. Nagahama and K. Yamazaki, "Motion
       Measurement and Segmentation Toward Automated Sewing Operations",
       sections IV-A and VI-D.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.preprocessing import PlanarProjector
    >>> trial = np.array([[0.1, 0.8, 0.3, 0.5, 0.9, 0.2],
    ...                   [0.2, 0.8, 0.4, np.nan, np.nan, np.nan]])
    >>> PlanarProjector(vertical_axis="y").fit_transform([trial])[0]
    array([[0.1, 0.3, 0.5, 0.2],
           [0.2, 0.4, nan, nan]])
    """

    _parameter_constraints: dict = {
        "vertical_axis": [StrOptions({"y", "z", "fit"})],
    }

    def __init__(self, vertical_axis="y"):
        self.vertical_axis = vertical_axis

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True
        return tags

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Learn the horizontal plane (``"fit"``) or set the fixed one.

        Parameters
        ----------
        X : trial collection
            Marker positions: list of ``(n_frames_i, 3 * n_markers)`` arrays or
            NaN-padded ``(n_trials, n_frames, 3 * n_markers)`` array. NaN marks
            occluded markers.
        y : None
            Ignored.

        Returns
        -------
        self : object
            Fitted projector.
        """
        trials = check_trials(self, X, reset=True, allow_nan=True)
        _check_triples(self.n_channels_in_)
        self.n_markers_ = self.n_channels_in_ // 3
        if self.vertical_axis == "fit":
            points = np.concatenate(trials, axis=0).reshape(-1, 3)
            points = points[np.isfinite(points).all(axis=1)]
            if points.shape[0] < 3:
                raise ValueError(
                    "vertical_axis='fit' needs at least 3 finite marker positions "
                    f"to fit a plane; got {points.shape[0]}."
                )
            components, normal, mean, singular = _fit_plane(points)
            if singular[1] <= 1e-9 * max(singular[0], np.finfo(float).tiny):
                raise ValueError(
                    "vertical_axis='fit' needs marker positions that span a plane; "
                    f"the {points.shape[0]} finite positions lie on one line or "
                    "point."
                )
            self.components_, self.normal_, self.mean_ = components, normal, mean
        else:
            vertical = _AXES.index(self.vertical_axis)
            eye = np.eye(3)
            self.components_ = eye[list(_KEPT[self.vertical_axis])]
            self.normal_ = eye[vertical]
            self.mean_ = np.zeros(3)
        return self

    def transform(self, X):
        """Project every marker of every frame onto the plane.

        Parameters
        ----------
        X : trial collection
            Marker positions with ``n_channels_in_`` channels.

        Returns
        -------
        X_plane : trial collection
            ``(n_frames_i, 2 * n_markers_)`` plane coordinates per trial,
            ``(u, v)`` per marker in input marker order, in the form of `X`.
        """
        check_is_fitted(self)
        trials, form = check_trials(
            self, X, reset=False, allow_nan=True, return_form=True
        )
        out = []
        for trial in trials:
            markers = trial.reshape(trial.shape[0], self.n_markers_, 3)
            occluded = np.isnan(markers).any(axis=2)
            plane = markers @ self.components_.T
            plane[occluded] = np.nan
            out.append(plane.reshape(trial.shape[0], 2 * self.n_markers_))
        return restore_form(out, form)

    def get_feature_names_out(self, input_features=None):
        """Get the names of the output channels.

        Parameters
        ----------
        input_features : array-like of str, default=None
            Names of the ``n_channels_in_`` input channels. ``None`` means
            ``marker0_x, marker0_y, marker0_z, marker1_x, ...``.

        Returns
        -------
        feature_names_out : ndarray of str objects
            For fixed axes the input names of the kept coordinates; for
            ``"fit"`` ``<marker>_u`` and ``<marker>_v``, with ``<marker>`` the
            common prefix of the marker's three input names (``markerM``
            when they share none).
        """
        check_is_fitted(self)
        if input_features is None:
            input_features = [
                f"marker{m}_{axis}" for m in range(self.n_markers_) for axis in _AXES
            ]
        input_features = [str(name) for name in input_features]
        if len(input_features) != self.n_channels_in_:
            raise ValueError(
                f"input_features must have {self.n_channels_in_} names (one per "
                f"channel); got {len(input_features)}."
            )
        names = []
        for m in range(self.n_markers_):
            triple = input_features[3 * m : 3 * m + 3]
            if self.vertical_axis == "fit":
                prefix = _common_prefix(triple) or f"marker{m}"
                names += [f"{prefix}_u", f"{prefix}_v"]
            else:
                names += [triple[i] for i in _KEPT[self.vertical_axis]]
        return np.asarray(names, dtype=object)


def _common_prefix(names):
    prefix = names[0]
    for name in names[1:]:
        while not name.startswith(prefix):
            prefix = prefix[:-1]
    return prefix.rstrip("._-: ")
