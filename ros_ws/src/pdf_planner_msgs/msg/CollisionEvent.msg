# A collision detected by the simulator.

uint8 KIND_OBSTACLE = 0              # the AUV entered an obstacle polygon
uint8 KIND_VEHICLE = 1               # two AUVs came closer than the collision distance
uint8 KIND_BOUNDARY = 2              # the AUV left the ROI W

builtin_interfaces/Time stamp        # simulated time of the collision
uint64 step                          # simulation step index k
uint8 kind                           # one of the KIND_* constants
uint32 auv_id                        # id of the AUV that collided
int64 other_id                       # obstacle id or other AUV id, -1 for the boundary
float64 x                            # [m] AUV position, east
float64 y                            # [m] AUV position, north
float64 distance                     # [m] separation to the other body (0 inside an obstacle)
