"""What a run is scored with: metrics, the baselines, the scene the visualizer draws."""
