# The states of all AUVs at one simulation step, published by the simulator once per step.

builtin_interfaces/Time stamp        # simulated time t_k of the step
uint64 step                          # simulation step index k
uint32 obstacles_known               # obstacles sensed so far: answer only with an ObstacleMap this full
VehicleState[] vehicles              # one state per AUV, by auv_id ascending
