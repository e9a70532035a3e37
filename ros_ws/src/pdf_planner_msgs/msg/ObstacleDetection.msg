# An obstacle B_i sensed online (paper Section IV): a convex polygon in the local ROI frame.

builtin_interfaces/Time stamp        # simulated time at which it was first sensed
uint32 obstacle_id                   # id of the obstacle, unique in the scenario
uint32 detected_by_auv_id            # id of the AUV that sensed it first
float64[] vertices_x                 # [m] polygon vertices, x, counter-clockwise, not closed
float64[] vertices_y                 # [m] polygon vertices, y
