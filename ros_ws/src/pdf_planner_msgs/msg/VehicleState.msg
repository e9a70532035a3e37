# The state of one AUV at a simulation step (paper eq. 1), in the local ROI frame.

builtin_interfaces/Time stamp        # simulated time of the state
uint32 auv_id                        # id of the AUV
uint64 step                          # simulation step index k
float64 x                            # [m] position, east
float64 y                            # [m] position, north
float64 ground_velocity_x            # [m/s] velocity over ground x_dot, east
float64 ground_velocity_y            # [m/s] velocity over ground, north
float64 surge_velocity               # [m/s] body-frame velocity relative to the water, forward
float64 sway_velocity                # [m/s] body-frame velocity relative to the water, port
float64 heading_rad                  # [rad] yaw of the body x axis, ENU (0 = +x, CCW positive)
float64 yaw_rate                     # [rad/s] body yaw rate
float64 energy                       # [m^2/s] integral of |x_dot - v|^2 since t_0 (eq. 3, R = I)
bool active                          # false once the AUV has collided or left the ROI
