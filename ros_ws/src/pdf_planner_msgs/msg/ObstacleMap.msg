# Every obstacle sensed so far by any AUV, latched (transient-local) so late joiners get them all.

builtin_interfaces/Time stamp        # simulated time of the latest detection
ObstacleDetection[] obstacles        # all obstacles known at stamp, by obstacle_id ascending
