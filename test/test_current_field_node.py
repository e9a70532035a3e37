"""current_field node on a real rclpy executor: served numbers, latched identity, refusals."""
from __future__ import annotations

import math

import numpy as np
import pytest
import rclpy
import yaml
from rclpy.parameter import Parameter

from pdf_planner.core.ocean.network import CurrentModel, training_cache_key
from pdf_planner.core.scenario import default_scenario_path, load_scenario
from pdf_planner.nodes import topics
from pdf_planner.nodes.current_field import CurrentFieldNode
from pdf_planner_msgs.msg import CurrentModelInfo
from pdf_planner_msgs.srv import CurrentVelocity
from ros_helpers import ros_context, spin_until, spinning


@pytest.fixture
def tiny_scenario(tmp_path):
    """The paper's mission with a tiny, fast training configuration."""
    raw = yaml.safe_load(default_scenario_path().read_text(encoding='utf-8'))
    raw['current'].update(hidden_units=4, training_grid=[5, 5], training_interval_s=8100.0,
                          max_epochs=5)
    path = tmp_path / 'tiny.yaml'
    path.write_text(yaml.safe_dump(raw), encoding='utf-8')
    return path


def _node(context, scenario_path, cache_dir) -> CurrentFieldNode:
    return CurrentFieldNode(context=context, parameter_overrides=[
        Parameter('scenario', value=str(scenario_path)),
        Parameter('cache_dir', value=str(cache_dir))])


def _call(executor, client, **fields) -> CurrentVelocity.Response:
    future = client.call_async(CurrentVelocity.Request(**fields))
    assert spin_until(executor, future.done, timeout_s=10.0)
    return future.result()


def test_service_answers_like_the_core_model_and_refuses_bad_queries(tiny_scenario, tmp_path):
    cache = tmp_path / 'cache'
    with ros_context() as context:
        server = _node(context, tiny_scenario, cache)
        client_node = rclpy.create_node('current_client', context=context)
        infos: list[CurrentModelInfo] = []
        client_node.create_subscription(CurrentModelInfo, topics.CURRENT_MODEL, infos.append,
                                        topics.LATCHED)
        client = client_node.create_client(CurrentVelocity, topics.CURRENT_VELOCITY)
        with spinning(context, server, client_node) as executor:
            assert client.wait_for_service(timeout_sec=10.0)
            cached = cache / f'current_{training_cache_key(load_scenario(tiny_scenario))}.npz'
            core = CurrentModel.load(cached)
            rng = np.random.default_rng(0)
            x = rng.uniform(0.0, 90000.0, 50)
            y = rng.uniform(0.0, 82510.0, 50)
            t = rng.uniform(0.0, 32400.0, 50)
            response = _call(executor, client, x=x.tolist(), y=y.tolist(), t=t.tolist())
            assert response.success, response.message
            expected = core.predict(np.column_stack([x, y]), t)
            np.testing.assert_array_equal(np.column_stack([response.u, response.v]), expected)
            assert response.model_id == core.model_id
            assert response.model_version == 1

            assert spin_until(executor, lambda: bool(infos), timeout_s=10.0)
            info = infos[-1]
            assert (info.model_id, info.version, info.hidden_units) == (core.model_id, 1, 4)
            assert info.effective_parameters == core.metadata['training']['gamma']
            assert info.training_rmse > 0.0
            assert (info.time_min_s, info.time_max_s) == (0.0, 32400.0)
            assert 'synthetic' in info.data_source

            bad = {
                'lengths differ': dict(x=[1.0, 2.0], y=[1.0], t=[0.0, 0.0]),
                'NaN': dict(x=[1.0], y=[math.nan], t=[0.0]),
                'outside W': dict(x=[-50000.0], y=[1000.0], t=[0.0]),
                'outside the model data': dict(x=[1000.0], y=[1000.0], t=[1e6]),
            }
            for reason, fields in bad.items():
                refused = _call(executor, client, **fields)
                assert not refused.success
                assert reason in refused.message
                assert len(refused.u) == 0 and refused.model_id == core.model_id

            empty = _call(executor, client, x=[], y=[], t=[])
            assert empty.success and len(empty.u) == 0
            again = _call(executor, client, x=[1000.0], y=[2000.0], t=[60.0])
            assert again.success
            np.testing.assert_array_equal(
                [again.u[0], again.v[0]], core.predict(np.array([[1000.0, 2000.0]]), 60.0)[0])


def test_a_cached_model_is_served_instead_of_retraining(tiny_scenario, tmp_path):
    cache = tmp_path / 'cache'
    with ros_context() as context:
        first = _node(context, tiny_scenario, cache)
        first_id = first.model_id
        first.destroy_node()
        cached = cache / f'current_{training_cache_key(load_scenario(tiny_scenario))}.npz'
        model = CurrentModel.load(cached)
        CurrentModel(w1=model.w1, b1=model.b1, w2=model.w2, b2=model.b2 + 0.01,
                     input_min=model.input_min, input_max=model.input_max,
                     target_min=model.target_min, target_max=model.target_max,
                     metadata=model.metadata).save(cached)
        second = _node(context, tiny_scenario, cache)
        try:
            assert second.model_id == CurrentModel.load(cached).model_id != first_id
        finally:
            second.destroy_node()
