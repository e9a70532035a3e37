"""current_field node: trains (or loads) the eq. 20 current model and serves batched queries."""
from __future__ import annotations

import array
from pathlib import Path

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from pdf_planner.support.cache import cache_directory
from pdf_planner.core.ocean.network import (CurrentModel, TrainbrOptions, TrainingReport,
                                            query_refusal, train_trainbr, training_cache_key,
                                            training_set)
from pdf_planner.core.ocean.source import ocean_from_scenario
from pdf_planner.core.scenario import default_scenario_path, load_scenario
from pdf_planner.msgs.current import encode_current_model
from pdf_planner.nodes import topics
from pdf_planner.nodes.executors import run_nodes
from pdf_planner_msgs.msg import CurrentModelInfo
from pdf_planner_msgs.srv import CurrentVelocity

LOG_EVERY_EPOCHS = 25


def _doubles(values: np.ndarray) -> array.array:
    """A float64 array as an array.array, which a ROS sequence field takes without checks."""
    return array.array('d', np.ascontiguousarray(values, dtype=float).tobytes())


class CurrentFieldNode(Node):
    """Serves v(x, y, t) of eq. 20 on topics.CURRENT_VELOCITY; latches its identity."""

    def __init__(self, **kwargs) -> None:
        super().__init__('current_field', **kwargs)
        scenario_path = self.declare_parameter(
            'scenario', str(default_scenario_path()),
            ParameterDescriptor(description='path of the scenario YAML')).value
        cache_dir = self.declare_parameter(
            'cache_dir', str(cache_directory('current_models')),
            ParameterDescriptor(description='directory of trained models keyed by the hash of '
                                            'the training configuration; empty: no cache')).value
        self.scenario = load_scenario(scenario_path)
        self.settings = self.scenario.settings.current
        self.model = self._load_or_train(Path(cache_dir) if cache_dir else None)
        self.model_id = self.model.model_id
        self.version = 1
        self._info_publisher = self.create_publisher(
            CurrentModelInfo, topics.CURRENT_MODEL, topics.LATCHED)
        self._service = self.create_service(
            CurrentVelocity, topics.CURRENT_VELOCITY, self._on_query, qos_profile=topics.SERVICE)
        self._info_publisher.publish(self.model_message())
        self.get_logger().info(
            f'serving current model {self.model_id} v{self.version} on '
            f'{topics.CURRENT_VELOCITY}')

    def _load_or_train(self, cache_dir: Path | None) -> CurrentModel:
        """The cached model for this configuration, or a freshly trained (and cached) one."""
        cache_path = None
        if cache_dir is not None:
            cache_path = cache_dir / f'current_{training_cache_key(self.scenario)}.npz'
            if cache_path.is_file():
                try:
                    model = CurrentModel.load(cache_path)
                except ValueError as error:
                    self.get_logger().warning(f'ignoring the cached model: {error}')
                else:
                    self.get_logger().info(f'loaded cached current model {cache_path}')
                    return model
        ocean = ocean_from_scenario(self.scenario)
        inputs, targets = training_set(self.scenario, ocean, self.settings)
        self.get_logger().info(
            f'training eq. 20 (s = {self.settings.hidden_units}) on {len(inputs)} samples of '
            f'{ocean.describe()}')
        model, report = train_trainbr(
            inputs, targets, hidden_units=self.settings.hidden_units,
            options=TrainbrOptions(max_epochs=self.settings.max_epochs),
            seed=self.settings.init_seed, data_source=ocean.describe(), progress=self._progress)
        self.get_logger().info(
            f'trained in {report.seconds:.1f} s, {report.epochs} epochs ({report.stop_reason}): '
            f'RMSE {report.training_rmse_mps:.4f} m/s, gamma {report.gamma:.1f} of '
            f'{report.parameter_count}, alpha {report.alpha:.3g}, beta {report.beta:.3g}')
        if cache_path is not None:
            try:
                model.save(cache_path)
            except OSError as error:
                self.get_logger().warning(f'cannot cache the model at {cache_path}: {error}')
        return model

    def _progress(self, epoch: int, report: TrainingReport) -> None:
        """Log the trainbr state every few epochs."""
        if epoch % LOG_EVERY_EPOCHS == 0:
            self.get_logger().info(
                f'epoch {epoch}: RMSE {report.training_rmse_mps:.4f} m/s, gamma '
                f'{report.gamma:.1f}, mu {report.mu:.3g}')

    def model_message(self) -> CurrentModelInfo:
        """The latched identity of the model being served, with its weights."""
        return encode_current_model(self.model, version=self.version)

    def _on_query(self, request: CurrentVelocity.Request,
                  response: CurrentVelocity.Response) -> CurrentVelocity.Response:
        """Answer a batched query, or refuse it with success=false and a message."""
        response.model_id = self.model_id
        response.model_version = self.version
        x, y, t = (np.frombuffer(values, dtype=float)
                   for values in (request.x, request.y, request.t))
        if not len(x) == len(y) == len(t):
            return self._refuse(response, f'x, y, t: lengths differ ({len(x)}, {len(y)}, '
                                          f'{len(t)})')
        points = np.column_stack([x, y])
        message = query_refusal(points, t, roi=self.scenario.roi, model=self.model,
                                settings=self.settings)
        if message:
            return self._refuse(response, message)
        velocity = self.model.predict(points, t)
        response.u = _doubles(velocity[:, 0])
        response.v = _doubles(velocity[:, 1])
        response.success = True
        return response

    def _refuse(self, response: CurrentVelocity.Response,
                message: str) -> CurrentVelocity.Response:
        """A failed response, logged."""
        self.get_logger().warning(f'refused a current query: {message}')
        response.success = False
        response.message = message
        return response


def main(args: list[str] | None = None) -> None:
    """Run the current_field node until shutdown."""
    run_nodes('current_field', lambda: [CurrentFieldNode()], args=args)
