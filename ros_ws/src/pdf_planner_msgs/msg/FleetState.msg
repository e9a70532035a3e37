# The states of all AUVs at one simulation step (paper eq. 1), published by the simulator once
# per step, in the local ROI frame. A struct of arrays, like sensor_msgs/JointState: entry i of
# every array belongs to AUV auv_id[i] (ascending), so that a planner reads a step without one
# Python object per AUV.

builtin_interfaces/Time stamp        # simulated time t_k of the step
uint64 step                          # simulation step index k
uint32 obstacles_known               # obstacles sensed so far: answer only with an ObstacleMap this full
uint32[] auv_id                      # id of each AUV
float64[] x                          # [m] position, east
float64[] y                          # [m] position, north
float64[] ground_velocity_x          # [m/s] velocity over ground x_dot, east
float64[] ground_velocity_y          # [m/s] velocity over ground, north
float64[] surge_velocity             # [m/s] body-frame velocity relative to the water, forward
float64[] sway_velocity              # [m/s] body-frame velocity relative to the water, port
float64[] heading_rad                # [rad] yaw of the body x axis, ENU (0 = +x, CCW positive)
float64[] yaw_rate                   # [rad/s] body yaw rate
float64[] energy                     # [m^2/s] integral of |x_dot - v|^2 since t_0 (eq. 3, R = I)
bool[] active                        # false once the AUV has collided or left the ROI
bool[] stale                         # true while its planner is stale: it keeps its last command
