# A planner's answer for one simulation step: the heading of -grad U (paper eqs. 21-22).

builtin_interfaces/Time stamp        # simulated time t_k of the step it answers
uint32 auv_id                        # id of the commanding AUV's planner
uint64 step                          # simulation step index k the command is for
float64 heading_rad                  # [rad] commanded course over ground, ENU (0 = +x, CCW positive)
float64 speed_mps                    # [m/s] commanded speed over ground
float64 gradient_x                   # [1/m] d U / d x at the AUV (eq. 21, all terms)
float64 gradient_y                   # [1/m] d U / d y at the AUV
float64 attraction_gradient_x        # [1/m] d (w_f U_att) / d x, eqs. 13-15
float64 attraction_gradient_y        # [1/m] d (w_f U_att) / d y
float64 obstacle_gradient_x          # [1/m] d U_obs / d x, eqs. 16-17 (obstacles and ROI boundary)
float64 obstacle_gradient_y          # [1/m] d U_obs / d y
float64 repulsion_gradient_x         # [1/m] d (sum U_rep) / d x, eqs. 18-19
float64 repulsion_gradient_y         # [1/m] d (sum U_rep) / d y
float64 flow_gradient_x              # [1/m] d (w_E phi) / d x = -w_E v_x, potential-flow term
float64 flow_gradient_y              # [1/m] d (w_E phi) / d y = -w_E v_y
bool escaping                        # true while the local-minimum escape overrides the gradient
