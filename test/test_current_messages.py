"""CurrentModelInfo <-> the eq.-20 network: a recorded message evaluates the served current."""
from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from pdf_planner.core.ocean.network import CurrentModel
from pdf_planner.msgs.current import decode_current_model, encode_current_model
from pdf_planner_msgs.msg import CurrentModelInfo

HIDDEN = 5


def network() -> CurrentModel:
    rng = np.random.default_rng(0)
    return CurrentModel(
        w1=rng.normal(size=(HIDDEN, 3)), b1=rng.normal(size=HIDDEN),
        w2=rng.normal(size=(2, HIDDEN)), b2=rng.normal(size=2), input_min=[0.0, 0.0, 0.0],
        input_max=[9e4, 8e4, 3.24e4], target_min=[-0.5, -0.4], target_max=[0.6, 0.3],
        metadata={'data_source': 'test', 'training': {'gamma': 12.5}})


def test_the_recorded_message_predicts_exactly_what_the_served_model_does():
    model = network()
    sent = encode_current_model(model, version=3)
    received = deserialize_message(serialize_message(sent), CurrentModelInfo)
    assert (received.model_id, received.version, received.hidden_units) == (
        model.model_id, 3, HIDDEN)
    assert received.effective_parameters == 12.5
    points = np.random.default_rng(1).uniform([0.0, 0.0], [9e4, 8e4], size=(50, 2))
    np.testing.assert_array_equal(decode_current_model(received).predict(points, 5000.0),
                                  model.predict(points, 5000.0))


def test_missing_or_mismatched_weights_are_refused_by_name():
    msg = encode_current_model(network(), version=1)
    msg.w2 = msg.w2[:-1]
    with pytest.raises(ValueError, match='CurrentModelInfo.w2: 9 values, expected 10'):
        decode_current_model(msg)
    with pytest.raises(ValueError, match='CurrentModelInfo.w1: 0 values'):
        decode_current_model(CurrentModelInfo(hidden_units=HIDDEN))
    msg = encode_current_model(network(), version=1)
    msg.model_id = 'not-its-hash'
    with pytest.raises(ValueError, match='model_id'):
        decode_current_model(msg)
