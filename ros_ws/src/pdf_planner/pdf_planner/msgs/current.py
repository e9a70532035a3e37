"""CurrentModelInfo message <-> the eq.-20 network it describes."""
from __future__ import annotations

import numpy as np

from pdf_planner.core.ocean.network import ARRAYS, CurrentModel
from pdf_planner_msgs.msg import CurrentModelInfo


def encode_current_model(model: CurrentModel, *, version: int) -> CurrentModelInfo:
    """The latched identity of a served model, with its weights."""
    training = model.metadata.get('training', {})
    low, high = model.time_span_s
    msg = CurrentModelInfo(
        model_id=model.model_id, version=version,
        data_source=str(model.metadata.get('data_source', '')),
        trained_at=str(model.metadata.get('trained_at', '')), hidden_units=model.hidden_units,
        training_rmse=float(training.get('training_rmse_mps', 0.0)),
        effective_parameters=float(training.get('gamma', 0.0)), time_min_s=low,
        time_max_s=high)
    for name in ARRAYS:
        setattr(msg, name, np.asarray(getattr(model, name), dtype=float).ravel().tolist())
    return msg


def decode_current_model(msg: CurrentModelInfo) -> CurrentModel:
    """The network of a CurrentModelInfo; ValueError (naming the field) if it carries none."""
    hidden = int(msg.hidden_units)
    shapes = {'w1': (hidden, 3), 'b1': (hidden,), 'w2': (2, hidden), 'b2': (2,)}
    arrays = {}
    for name in ARRAYS:
        values = np.asarray(getattr(msg, name), dtype=float)
        shape = shapes.get(name, values.shape)
        if hidden < 1 or values.size != int(np.prod(shape)):
            raise ValueError(f'CurrentModelInfo.{name}: {values.size} values, expected '
                             f'{int(np.prod(shape))} for {hidden} hidden units')
        arrays[name] = values.reshape(shape)
    model = CurrentModel(**arrays)
    if model.model_id != msg.model_id:
        raise ValueError(f'CurrentModelInfo.model_id: {msg.model_id} does not match its weights '
                         f'({model.model_id})')
    return model
