"""save_model / load_model: same predictions elsewhere, tampered files refused."""

import json
import pickle
import subprocess
import sys
import textwrap
import warnings
import zipfile

import numpy as np
import pytest
from numpy.testing import assert_array_equal
from sklearn.frozen import FrozenEstimator
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import make_pipeline

from sksew.datasets import make_calibration_sweep
from sksew.io import load_model, save_model
from sksew.neighbors import DTWNearestTemplate
from sksew.preprocessing import FingerWidthCalibrator, LowPassFilter, PlanarProjector
from sksew.segmentation import GPHSMMSegmenter, RegimeSegmenter
from sksew.utils.discovery import all_estimators

sio = pytest.importorskip("skops.io", reason="model files need the skops extra")
Untrusted = sio.exceptions.UntrustedTypesFoundException


def _trials(n_channels, seed=0, lengths=(60, 75, 90, 66)):
    rng = np.random.default_rng(seed)
    return [np.cumsum(rng.normal(size=(n, n_channels)), axis=0) for n in lengths]


def _force_pipeline():
    sweep = make_calibration_sweep(0, random_state=0)
    raw = np.repeat(sweep[["raw"]].to_numpy(), 2, axis=1)
    calibrator = FingerWidthCalibrator().fit([raw], [sweep["force"].to_numpy()])
    model = make_pipeline(
        FrozenEstimator(calibrator), LowPassFilter(4.0, fs=100.0), DTWNearestTemplate()
    )
    X = [np.abs(t) for t in _trials(2)]
    return model.fit(X, np.array(["one", "several", "one", "several"])), X


def _motion_pipeline():
    model = make_pipeline(
        PlanarProjector("y"),
        GPHSMMSegmenter(
            2, min_length=5, max_length=15, max_iter=3, n_init=1, random_state=0
        ),
    )
    return model.fit(_trials(6)), _trials(6, 1)


def _regime():
    unit = GPHSMMSegmenter(3, min_length=4, max_length=12, max_iter=3, n_init=1)
    model = RegimeSegmenter(2, segmenter=unit, random_state=0)
    return model.fit(_trials(2)), _trials(2, 1)


@pytest.fixture(scope="module")
def models():
    # Fits of tiny data may warn about convergence; these tests do not care.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        force, X_force = _force_pipeline()
        motion, X_motion = _motion_pipeline()
        regime, X_regime = _regime()
    return {
        "force": (force, X_force),
        "motion": (motion, X_motion),
        "regime": (regime, X_regime),
    }


def _predictions(model, X):
    out = model.predict(X)
    return np.concatenate(out) if isinstance(out, list) else np.asarray(out)


def test_fresh_interpreter_predicts_the_same(models, tmp_path):
    for name, (model, X) in models.items():
        save_model(model, tmp_path / f"{name}.skops")
        with open(tmp_path / f"{name}.X.pkl", "wb") as f:
            pickle.dump(X, f)
    script = textwrap.dedent(
        """
        import pickle, sys
        from pathlib import Path
        import numpy as np
        from sksew.io import load_model

        folder = Path(sys.argv[1])
        for name in sys.argv[2:]:
            model = load_model(folder / f"{name}.skops")
            X = pickle.loads((folder / f"{name}.X.pkl").read_bytes())
            out = model.predict(X)
            out = np.concatenate(out) if isinstance(out, list) else np.asarray(out)
            np.save(folder / f"{name}.out.npy", out)
        """
    )
    subprocess.run(
        [sys.executable, "-c", script, str(tmp_path), *models],
        check=True,
        capture_output=True,
        text=True,
    )
    for name, (model, X) in models.items():
        (
            assert_array_equal(
                np.load(tmp_path / f"{name}.out.npy"), _predictions(model, X)
            ),
            name,
        )


def test_pipelines_load_as_pipelines(models, tmp_path):
    model, X = models["force"]
    loaded = load_model(save_model(model, tmp_path / "force.skops"))
    assert [type(step).__name__ for step in loaded] == [
        "FrozenEstimator",
        "LowPassFilter",
        "DTWNearestTemplate",
    ]
    assert loaded.get_params()["lowpassfilter__cutoff"] == 4.0


def test_every_type_an_estimator_holds_is_trusted(models):
    from sksew.segmentation._gphsmm_gibbs import Segments

    public = {f"{c.__module__}.{c.__name__}" for _, c in all_estimators()}
    held = {f"{Segments.__module__}.Segments"}
    seen = set()
    for model, _ in models.values():
        seen |= set(sio.get_untrusted_types(data=sio.dumps(model)))
    assert seen <= public | held
    assert held <= seen  # the GP-HSMM's segments are trusted for a reason


def _tamper(path, edit):
    """Rewrite schema.json of the skops file at ``path`` with ``edit``."""
    with zipfile.ZipFile(path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    schema = json.loads(members["schema.json"])
    edit(schema)
    members["schema.json"] = json.dumps(schema).encode()
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)


def _function(module, name):
    return {"__class__": name, "__module__": module, "__loader__": "FunctionNode"}


@pytest.mark.parametrize(("module", "name"), [("os", "system"), ("builtins", "eval")])
def test_a_function_put_into_a_parameter_is_refused(tmp_path, module, name):
    path = save_model(LowPassFilter(4.0, fs=100.0).fit(_trials(2)), tmp_path / "m")

    def edit(schema):
        schema["content"]["content"]["cutoff"] = _function(module, name)

    _tamper(path, edit)
    with pytest.raises(Untrusted, match=rf"does not trust: {module}\.{name}\."):
        load_model(path)


@pytest.mark.parametrize(("module", "name"), [("os", "system"), ("builtins", "eval")])
def test_a_tampered_class_is_refused(tmp_path, module, name):
    path = save_model(
        DTWNearestTemplate().fit(_trials(1), list("abab")), tmp_path / "m"
    )

    def edit(schema):
        schema["__module__"], schema["__class__"] = module, name

    _tamper(path, edit)
    with pytest.raises(Untrusted, match=rf"{module}\.{name}"):
        load_model(path)


def test_a_tampered_pipeline_step_is_refused(models, tmp_path):
    path = save_model(models["force"][0], tmp_path / "force.skops")

    def edit(schema):
        steps = schema["content"]["content"]["steps"]["content"]
        steps[1]["content"][1] = _function("os", "system")

    _tamper(path, edit)
    with pytest.raises(Untrusted, match=r"force\.skops holds 1 type.*os\.system"):
        load_model(path)


def test_a_pickle_is_refused_with_a_hint(tmp_path):
    path = tmp_path / "model.pkl"
    path.write_bytes(pickle.dumps(LowPassFilter(4.0)))
    with pytest.raises(ValueError, match=r"model\.pkl: .*looks like a pickle"):
        load_model(path)


def test_a_search_is_refused_on_save_with_the_fix(tmp_path):
    X, y = _trials(1), np.array(list("abab"))
    search = GridSearchCV(DTWNearestTemplate(), {"window": [None, 5]}, cv=2).fit(X, y)
    with pytest.raises(Untrusted, match="Save its best_estimator_ instead"):
        save_model(search, tmp_path / "search.skops")
    assert not (tmp_path / "search.skops").exists()
    assert load_model(save_model(search.best_estimator_, tmp_path / "best.skops"))


def test_another_version_loads_with_a_warning(tmp_path):
    path = save_model(LowPassFilter(4.0, fs=100.0).fit(_trials(2)), tmp_path / "m")
    with zipfile.ZipFile(path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    members["sksew_versions.json"] = b'{"sksew": "0.0.1", "scikit-learn": "1.0"}'
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    with pytest.warns(UserWarning, match="saved with sksew 0.0.1, scikit-learn 1.0"):
        load_model(path)


def test_a_plain_skops_file_of_sksew_estimators_loads(tmp_path):
    model = LowPassFilter(4.0, fs=100.0).fit(_trials(2))
    path = tmp_path / "plain.skops"
    sio.dump(model, path)
    with open(path, "rb") as f:
        assert load_model(f).get_params() == model.get_params()


def test_metadata_is_kept_beside_the_model(tmp_path):
    model = LowPassFilter(4.0, fs=100.0).fit(_trials(2))
    notes = {"markers": ["left_hand", "right hand"], "rate": 120.0, "x": None}
    path = save_model(model, tmp_path / "m.skops", metadata=notes)
    loaded, metadata = load_model(path, return_metadata=True)
    assert metadata == notes
    assert loaded.get_params() == model.get_params()
    assert load_model(path).get_params() == model.get_params()
    # None recorded, or a plain skops file: empty.
    bare = save_model(model, tmp_path / "bare.skops")
    assert load_model(bare, return_metadata=True)[1] == {}
    sio.dump(model, tmp_path / "plain.skops")
    assert load_model(tmp_path / "plain.skops", return_metadata=True)[1] == {}


@pytest.mark.parametrize(
    "metadata, fragment",
    [
        (["markers"], "must be a dict with string keys; got list"),
        ({1: "a"}, "must be a dict with string keys"),
        ({"a": np.arange(2)}, "JSON values only"),
        ({"a": float("nan")}, "JSON values only"),
    ],
)
def test_metadata_json_cannot_hold_is_refused_before_writing(
    tmp_path, metadata, fragment
):
    model = LowPassFilter(4.0, fs=100.0).fit(_trials(2))
    with pytest.raises(TypeError, match=fragment):
        save_model(model, tmp_path / "m.skops", metadata=metadata)
    assert not (tmp_path / "m.skops").exists()


def test_tampered_metadata_is_named(tmp_path):
    path = save_model(LowPassFilter(4.0, fs=100.0).fit(_trials(2)), tmp_path / "m")
    with zipfile.ZipFile(path, "a") as archive:
        archive.writestr("sksew_metadata.json", b"[1, 2]")
    with pytest.raises(ValueError, match="sksew_metadata.json must hold a JSON object"):
        load_model(path)
