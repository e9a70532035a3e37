"""Tests of the eq. 20 current model and its Bayesian-regularized LM training (trainbr)."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from pdf_planner.core.ocean.network import (CurrentModel, TrainbrOptions, _Network, query_refusal,
                                            train_trainbr, training_cache_key, training_set)
from pdf_planner.core.ocean.source import ocean_from_scenario
from pdf_planner.core.scenario import ScenarioError, default_scenario_path, scenario_from_mapping

L1, L2, TF = 90000.0, 82510.0, 32400.0


def _smooth_field(inputs: np.ndarray) -> np.ndarray:
    x, y, t = inputs[:, 0] / L1, inputs[:, 1] / L2, inputs[:, 2] / TF
    u = 0.2 + 0.1 * np.sin(2.0 * x + t) * np.cos(y)
    v = -0.1 + 0.08 * np.cos(3.0 * y - 2.0 * t) + 0.05 * x
    return np.column_stack([u, v])


def _samples(count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform([0.0, 0.0, 0.0], [L1, L2, TF], size=(count, 3))


def _rmse(error: np.ndarray) -> float:
    return float(np.sqrt((error ** 2).sum(axis=1).mean()))


def test_fits_a_known_smooth_field():
    inputs = _samples(600, seed=1)
    model, report = train_trainbr(inputs, _smooth_field(inputs), hidden_units=8,
                                  options=TrainbrOptions(max_epochs=150), seed=2)
    held_out = _samples(2000, seed=3)
    truth = _smooth_field(held_out)
    error = model.predict(held_out[:, :2], held_out[:, 2]) - truth
    mean_speed = np.hypot(*truth.T).mean()
    assert _rmse(error) < 0.02 * mean_speed
    assert report.training_rmse_mps < 0.02 * mean_speed
    assert report.epochs == 150 and report.stop_reason == 'max_epochs'
    assert report.parameter_count == 6 * 8 + 2 == model.parameter_count
    assert report.residual_count == 2 * 600


def test_trainbr_gamma_is_below_parameter_count_and_rises_with_data():
    rng = np.random.default_rng(4)
    gammas = []
    for count in (12, 40, 1500):
        inputs = _samples(count, seed=5)
        targets = _smooth_field(inputs) + rng.normal(0.0, 0.01, size=(count, 2))
        _, report = train_trainbr(inputs, targets, hidden_units=10,
                                  options=TrainbrOptions(max_epochs=100), seed=6)
        assert -1e-6 < report.gamma < report.parameter_count
        # After the last re-estimate: alpha = gamma / (2 E_W), beta = (N - gamma) / (2 E_D).
        assert report.alpha == pytest.approx(report.gamma / (2.0 * report.ssw))
        assert report.beta == pytest.approx(
            (report.residual_count - report.gamma) / (2.0 * report.sse_normalized))
        gammas.append(report.gamma)
    assert gammas == sorted(gammas)
    assert gammas[0] < 0.5 * gammas[-1]


def test_gauss_newton_terms_match_a_finite_difference_jacobian():
    rng = np.random.default_rng(7)
    net = _Network(rng.uniform(-1.0, 1.0, size=(15, 3)), hidden_units=4)
    params = rng.normal(size=6 * 4 + 2)
    err = rng.normal(size=2 * 15)
    hidden, _ = net.forward(params)
    jtj, jte = net.gauss_newton(params, hidden, err)
    numeric = np.empty((2 * 15, len(params)))
    step = 1e-6
    for i in range(len(params)):
        delta = np.zeros_like(params)
        delta[i] = step
        numeric[:, i] = (net.forward(params + delta)[1].T.ravel()
                         - net.forward(params - delta)[1].T.ravel()) / (2.0 * step)
    np.testing.assert_allclose(jtj, numeric.T @ numeric, atol=1e-7)
    np.testing.assert_allclose(jte, numeric.T @ err, atol=1e-7)


def _tiny_model() -> CurrentModel:
    inputs = _samples(200, seed=8)
    model, _ = train_trainbr(inputs, _smooth_field(inputs), hidden_units=5,
                             options=TrainbrOptions(max_epochs=20), seed=9,
                             data_source='smooth test field')
    return model


def test_predict_is_eq_20_on_normalized_inputs_and_outputs():
    model = _tiny_model()
    query = _samples(50, seed=10)
    scaled = 2.0 * (query - model.input_min) / (model.input_max - model.input_min) - 1.0
    hidden = 1.0 / (1.0 + np.exp(-(scaled @ model.w1.T + model.b1)))
    normalized = hidden @ model.w2.T + model.b2
    expected = ((normalized + 1.0) / 2.0 * (model.target_max - model.target_min)
                + model.target_min)
    np.testing.assert_allclose(model.predict(query[:, :2], query[:, 2]), expected, atol=1e-12)
    at_one_time = model.predict(query[:, :2], 600.0)
    np.testing.assert_allclose(at_one_time, model.predict(query[:, :2], np.full(50, 600.0)),
                               atol=1e-14)


def test_save_load_round_trip(tmp_path):
    model = _tiny_model()
    path = model.save(tmp_path / 'models' / 'current.npz')
    loaded = CurrentModel.load(path)
    query = _samples(30, seed=11)
    np.testing.assert_array_equal(loaded.predict(query[:, :2], query[:, 2]),
                                  model.predict(query[:, :2], query[:, 2]))
    assert loaded.model_id == model.model_id and len(model.model_id) == 16
    assert loaded.metadata == model.metadata
    assert loaded.metadata['data_source'] == 'smooth test field'
    assert loaded.metadata['training']['gamma'] > 0.0
    assert loaded.metadata['trained_at'].endswith('+00:00')
    assert loaded.time_span_s == model.time_span_s
    nudged = CurrentModel(w1=model.w1, b1=model.b1 + 1e-9, w2=model.w2, b2=model.b2,
                          input_min=model.input_min, input_max=model.input_max,
                          target_min=model.target_min, target_max=model.target_max)
    assert nudged.model_id != model.model_id


def test_bad_input_is_refused(tmp_path):
    model = _tiny_model()
    with pytest.raises(ValueError, match='points'):
        model.predict(np.zeros((4, 3)), 0.0)
    with pytest.raises(ValueError, match='t:'):
        model.predict(np.zeros((4, 2)), np.zeros(3))
    with pytest.raises(ValueError, match='targets'):
        train_trainbr(np.zeros((5, 3)), np.zeros((4, 2)), hidden_units=3)
    with pytest.raises(ValueError, match='NaN'):
        train_trainbr(np.full((5, 3), np.nan), np.zeros((5, 2)), hidden_units=3)
    (tmp_path / 'junk.npz').write_bytes(b'not a model')
    with pytest.raises(ValueError, match='not a current model'):
        CurrentModel.load(tmp_path / 'junk.npz')


def _scenario(**current):
    raw = yaml.safe_load(default_scenario_path().read_text(encoding='utf-8'))
    raw['current'].update(current)
    return scenario_from_mapping(raw)


def test_settings_training_set_and_cache_key_follow_the_scenario():
    scenario = _scenario(training_grid=[3, 4], training_interval_s=16200.0)
    settings = scenario.settings.current
    assert settings.training_grid == (3, 4) and settings.hidden_units == 20
    inputs, targets = training_set(scenario, ocean_from_scenario(scenario), settings)
    assert inputs.shape == (3 * 4 * 3, 3) and targets.shape == (36, 2)
    assert sorted(set(inputs[:, 2])) == [0.0, 16200.0, 32400.0]
    key = training_cache_key(scenario)
    assert key == training_cache_key(_scenario(training_grid=[3, 4], training_interval_s=16200.0))
    assert key != training_cache_key(_scenario(training_grid=[3, 5], training_interval_s=16200.0))
    with pytest.raises(ScenarioError, match='current.hidden_units'):
        _scenario(hidden_units=0)
    with pytest.raises(ScenarioError, match='current.training_grid'):
        _scenario(training_grid=[3])


def test_query_refusal_names_the_problem():
    model = _tiny_model()
    scenario = _scenario()
    settings = scenario.settings.current
    ok = np.array([[0.0, 0.0], [90000.0 + 9000.0, 82510.0]])
    check = dict(roi=scenario.roi, model=model, settings=settings)
    assert query_refusal(ok, np.array([0.0, 32400.0]), **check) == ''
    assert 'point 1' in query_refusal(ok + [0.0, 20000.0], np.zeros(2), **check)
    assert 'time 0' in query_refusal(ok, np.array([-7200.0, 0.0]), **check)
    assert 'NaN' in query_refusal(ok, np.array([np.nan, 0.0]), **check)
