"""Model files: fitted estimators saved and loaded safely with ``skops.io``.

A pickle runs whatever code its file names when it is loaded. A skops file is
a zip of a JSON description and NumPy arrays, and ``skops.io`` builds only
the types its caller trusts. :func:`load_model` trusts sksew's public
estimators (found by their public names, in the ``__all__`` of sksew's
subpackages) on top of what skops trusts by default (scikit-learn's
estimators, NumPy arrays and Python's plain containers), and refuses a file
that holds anything else, naming the type.
"""

import io
import json
import os
import warnings
import zipfile
from pathlib import Path

__all__ = ["load_model", "save_model"]

# Extra members of the zip: the versions the model was saved with, and the
# caller's metadata (save_model's `metadata`).
_VERSIONS = "sksew_versions.json"
_METADATA = "sksew_metadata.json"


def _skops():
    try:
        import skops.io as sio
    except ImportError as exc:
        raise ImportError(
            "Saving and loading models needs skops, which is the optional extra "
            "'skops': pip install \"sksew[skops]\"."
        ) from exc
    return sio


def _held_types():
    """Types that sksew's estimators hold and skops does not trust by default.

    Only plain records of arrays belong here: a GP-HSMM keeps its training
    segmentation as ``Segments(starts, lengths, classes)`` named tuples.
    """
    from sksew.segmentation._gphsmm_gibbs import Segments

    return [Segments]


def _trusted_types():
    """Type names (as skops writes them) of sksew's estimators and their parts."""
    from sksew.utils.discovery import all_estimators

    types = [cls for _, cls in all_estimators()] + _held_types()
    return {f"{cls.__module__}.{cls.__name__}" for cls in types}


def _versions():
    import sklearn

    import sksew

    return {"sksew": sksew.__version__, "scikit-learn": sklearn.__version__}


def _refused(sio, untrusted, what, fix):
    """skops's untrusted-types error with sksew's message, or None."""
    refused = sorted(set(untrusted) - _trusted_types())
    if not refused:
        return None
    error = sio.exceptions.UntrustedTypesFoundException(refused)
    # skops words its own message from the list; ours says what is trusted.
    error.args = (_message(refused, what) + fix,)
    return error


def _message(refused, what):
    return (
        f"{what} holds {len(refused)} type(s) that sksew does not trust: "
        f"{', '.join(refused)}. load_model trusts sksew's estimators, "
        "scikit-learn's estimators (Pipeline, FrozenEstimator, ...) and NumPy "
        "arrays, nothing that could run code when loaded."
    )


def save_model(estimator, path, *, metadata=None):
    """Save a fitted estimator or pipeline to a skops file.

    The file holds the estimator's parameters and fitted attributes as JSON
    and NumPy arrays (no pickle), and the versions of sksew and scikit-learn
    it was saved with. An estimator that :func:`load_model` would refuse
    (one holding a type sksew does not trust) is refused here, before
    anything is written.

    Parameters
    ----------
    estimator : estimator instance
        A fitted sksew estimator, or a scikit-learn :class:`~sklearn.pipeline.
        Pipeline` (or other scikit-learn estimator) of them.
    path : str or path-like
        File to write, conventionally with the suffix ``.skops``; an existing
        file is replaced.
    metadata : dict, default=None
        Facts about the model to keep with it, as JSON (string keys; strings,
        numbers, booleans, ``None``, lists and dicts of them), e.g. the
        markers or sensors its input comes from, which the model itself does
        not record (``sksew segment`` keeps its ``--markers`` there). Read
        back by ``load_model(path, return_metadata=True)``.

    Returns
    -------
    path : pathlib.Path
        The file written.

    See Also
    --------
    load_model : Load the file back, trusting only sksew's and
        scikit-learn's estimators.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import numpy as np
    >>> from sksew.io import load_model, save_model
    >>> from sksew.preprocessing import LowPassFilter
    >>> X = [np.random.default_rng(0).normal(size=(50, 2))]
    >>> model = LowPassFilter(4.0, fs=100.0).fit(X)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = save_model(model, pathlib.Path(folder) / "filter.skops")
    ...     loaded = load_model(path)
    >>> bool(np.array_equal(loaded.transform(X)[0], model.transform(X)[0]))
    True
    """
    notes = None if metadata is None else _metadata_text(metadata)
    sio = _skops()
    data = sio.dumps(estimator)
    fix = (
        " Save its best_estimator_ instead."
        if hasattr(estimator, "best_estimator_")
        else ""
    )
    error = _refused(
        sio, sio.get_untrusted_types(data=data), type(estimator).__name__, fix
    )
    if error is not None:
        raise error
    buffer = io.BytesIO(data)
    with zipfile.ZipFile(buffer, "a") as archive:
        archive.writestr(_VERSIONS, json.dumps(_versions()))
        if notes is not None:
            archive.writestr(_METADATA, notes)
    path = Path(os.fspath(path))
    path.write_bytes(buffer.getvalue())
    return path


def _metadata_text(metadata):
    """``metadata`` as JSON text, or an error naming what JSON cannot hold."""
    if not isinstance(metadata, dict) or not all(isinstance(k, str) for k in metadata):
        raise TypeError(
            f"metadata must be a dict with string keys; got {type(metadata).__name__}."
        )
    try:
        return json.dumps(metadata, allow_nan=False)
    except (TypeError, ValueError) as error:
        raise TypeError(
            f"metadata must hold JSON values only (strings, numbers, booleans, "
            f"None, lists and dicts of them): {error}. Convert arrays with "
            ".tolist()."
        ) from None


def _read(path):
    """The file's bytes and the name to report, for a path or a binary file."""
    if hasattr(path, "read"):
        data = path.read()
        name = getattr(path, "name", "<buffer>")
    else:
        name = os.fspath(path)
        data = Path(name).read_bytes()
    if not isinstance(data, bytes):
        raise TypeError(
            f"{name}: a model file must be read in binary mode; got "
            f"{type(data).__name__}."
        )
    if not zipfile.is_zipfile(io.BytesIO(data)):
        hint = (
            " It looks like a pickle, which runs code when loaded; load it with "
            "pickle only if you trust who made it, then save_model it."
            if data[:1] == b"\x80"
            else ""
        )
        raise ValueError(
            f"{name}: a model file must be a skops file (a zip archive) written "
            f"by save_model; got {len(data)} bytes that are not one.{hint}"
        )
    return data, name


def _saved_json(data, member):
    """``(text, value)`` of a JSON member of the zip (value None when it is
    not JSON), or None when the file has no such member."""
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        if member not in archive.namelist():
            return None
        text = archive.read(member)
    try:
        return text, json.loads(text)
    except ValueError:
        return text, None


def _saved_versions(data, name):
    """The versions recorded by save_model, or None for a plain skops file."""
    found = _saved_json(data, _VERSIONS)
    if found is None:
        return None
    text, saved = found
    if not (
        isinstance(saved, dict) and all(isinstance(v, str) for v in saved.values())
    ):
        raise ValueError(
            f"{name}: {_VERSIONS} must map package names to version strings; "
            f"got {text[:80]!r}. The file was not written by save_model."
        )
    return saved


def _saved_metadata(data, name):
    """The metadata save_model recorded, ``{}`` when there is none."""
    found = _saved_json(data, _METADATA)
    if found is None:
        return {}
    text, saved = found
    if not isinstance(saved, dict):
        raise ValueError(
            f"{name}: {_METADATA} must hold a JSON object; got {text[:80]!r}. The "
            "file was not written by save_model."
        )
    return saved


def load_model(path, *, return_metadata=False):
    """Load a model saved by :func:`save_model`, trusting only known types.

    Before anything is built, every type the file names is checked: sksew's
    public estimators and the types skops trusts by default (scikit-learn's
    estimators such as ``Pipeline`` and ``FrozenEstimator``, NumPy arrays
    and dtypes, Python's numbers, strings and containers) are trusted;
    anything else, such as a function like ``os.system`` or
    ``builtins.eval`` put into a tampered file, is refused with an error
    that names it. A model saved with another sksew or scikit-learn version
    loads with a warning naming both versions.

    Parameters
    ----------
    path : str, path-like or binary file
        The model file.
    return_metadata : bool, default=False
        Also return the metadata given to :func:`save_model`.

    Returns
    -------
    estimator : estimator instance
        The estimator or pipeline as it was saved.
    metadata : dict
        Only with ``return_metadata=True``: the metadata given to
        :func:`save_model` (``{}`` when none was).

    Raises
    ------
    skops.io.exceptions.UntrustedTypesFoundException
        If the file holds a type sksew does not trust (a ``TypeError``).
    ValueError
        If the file is not a skops file.

    See Also
    --------
    save_model : Write the file.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import numpy as np
    >>> from sksew.io import load_model, save_model
    >>> from sksew.neighbors import DTWNearestTemplate
    >>> t = np.linspace(0, 1, 30)
    >>> X, y = [np.sin(3 * t)[:, None], np.cos(3 * t)[:, None]], ["up", "down"]
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = save_model(DTWNearestTemplate().fit(X, y), f"{folder}/m.skops")
    ...     load_model(path).predict(X).tolist()
    ['up', 'down']

    Metadata kept with the model:

    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = save_model(
    ...         DTWNearestTemplate().fit(X, y), f"{folder}/m.skops",
    ...         metadata={"sensors": ["thumb"]},
    ...     )
    ...     model, metadata = load_model(path, return_metadata=True)
    >>> metadata
    {'sensors': ['thumb']}
    """
    sio = _skops()
    data, name = _read(path)
    untrusted = sio.get_untrusted_types(data=data)
    fix = (
        " Load it only if you trust its source, with skops.io.load(path, "
        "trusted=[...]) after reading the list."
    )
    error = _refused(sio, untrusted, name, fix)
    if error is not None:
        raise error
    saved = _saved_versions(data, name)
    metadata = _saved_metadata(data, name)
    model = sio.loads(data, trusted=untrusted)
    now = _versions()
    if saved is not None and saved != now:
        warnings.warn(
            f"{name} was saved with "
            + ", ".join(f"{k} {v}" for k, v in saved.items())
            + " and is loaded with "
            + ", ".join(f"{k} {v}" for k, v in now.items())
            + ". Check its predictions, or fit it again and save it.",
            UserWarning,
            stacklevel=2,
        )
    return (model, metadata) if return_metadata else model
