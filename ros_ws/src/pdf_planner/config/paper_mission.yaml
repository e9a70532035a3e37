# The paper's Section V mission (Ferrari, Foderaro, Tremblay): 12 AUVs, 5 obstacles, a 90 x 82.51 km
# ROI off New Jersey, 9 h at 1 s steps. SI units; positions in the local ROI frame (x east, y north,
# origin at the ROI's south-west corner, lon 74.1 W / lat 38.6 N).
name: paper_new_jersey
seed: 7

roi:
  length_x_m: 90000.0          # L1
  length_y_m: 82510.0          # L2
  lon_west_deg: -74.1          # the south-west corner on the Earth (core/geometry/geodesy.py)
  lat_south_deg: 38.6
  lon_east_deg: -73.0589       # implied by the corner and the size, checked (the paper's box,
  lat_north_deg: 39.3420       # -74.1..-72.7 x 38.6..39.5, is 120.9 x 100.1 km: W is its SW part)

time:
  start_s: 0.0                 # t_0
  end_s: 32400.0               # t_f = 9 h
  step_s: 1.0                  # t_s
  start_utc: null              # ISO 8601 UTC of t_0 (an HF-radar file's time origin; in the bag's
                               # metadata); null: none, the synthetic current has no date

fleet:
  count: 12                    # n
  speed_mps: 2.0               # speed over ground, PID reference
  fov_radius_m: 5000.0         # r
  clearance_m: 1000.0          # every start this far from the obstacles (sampled: the walls too)
  initial_positions: listed    # listed (below), grid (any n) or sampled: n draws of f*(x, t_0)
  sampling_draw: 0             # sampled: which draw (seeded by seed and it; compare several)
  # "deployed at arbitrary positions" (Fig. 5a): a line off the coast, west side of the ROI.
  initial_positions_m:
    - [8000.0, 8000.0]
    - [8000.0, 14500.0]
    - [8000.0, 21000.0]
    - [8000.0, 27500.0]
    - [8000.0, 34000.0]
    - [8000.0, 40500.0]
    - [8000.0, 47000.0]
    - [8000.0, 53500.0]
    - [8000.0, 60000.0]
    - [8000.0, 66500.0]
    - [14500.0, 73000.0]
    - [21000.0, 73000.0]

obstacles:                     # m = 5 fixed convex obstacles (squares), vertices CCW
  sensing_range_m: 10000.0     # an obstacle becomes known when an AUV comes this close
  collision_distance_m: 100.0  # two AUVs closer than this collide (two planner.auv_radius_m)
  polygons_m:
    - [[22000.0, 28000.0], [26000.0, 28000.0], [26000.0, 32000.0], [22000.0, 32000.0]]
    - [[44000.0, 56000.0], [48000.0, 56000.0], [48000.0, 60000.0], [44000.0, 60000.0]]
    - [[46000.0, 26000.0], [50000.0, 26000.0], [50000.0, 30000.0], [46000.0, 30000.0]]
    - [[66000.0, 34000.0], [70000.0, 34000.0], [70000.0, 38000.0], [66000.0, 38000.0]]
    - [[70000.0, 62000.0], [74000.0, 62000.0], [74000.0, 66000.0], [70000.0, 66000.0]]

track_detection:               # P_t of eqs. 5-8
  required_detections: 3       # k
  track_duration_s: 3600.0     # Delta T over which a target keeps speed and heading
  target_speed_min_mps: 1.0    # V_min
  target_speed_max_mps: 5.0    # V_max
  speed_samples: 4
  heading_samples: 36
  heading_distribution: uniform
  formula: binomial            # binomial (exact) or poisson (the paper's eq. 8)
  grid_cells: [128, 128]       # density grid over W for the FFT correlation
  start_stride: 4              # target start points every 4th cell in x and y (32 x 32)

mixture:                       # time-varying Gaussian mixture of eq. 9, m = 12 components
  collocation_count: 18        # M: every 30 min over 9 h
  drift: none                  # none: components move between their key frames; current: each
                               # mean drifts with the current from its first key frame (the
                               # later frames give covariances only), pdf_planner.core.mixture
  drift_step_s: 600.0          # current: the drifting means' key frames, one RK4 step apart
  components:
    - key_frames:
        - {time_s: 0.0, mean_m: [7100.0, 11600.0], covariance_m2: [[2.916e+07, -7.24e+05], [-7.24e+05, 4.489e+07]]}
        - {time_s: 32400.0, mean_m: [11900.0, 13000.0], covariance_m2: [[4.489e+07, 7.24e+05], [7.24e+05, 2.916e+07]]}
    - key_frames:
        - {time_s: 0.0, mean_m: [30300.0, 15600.0], covariance_m2: [[5.041e+07, 3.33e+06], [3.33e+06, 4.489e+07]]}
        - {time_s: 32400.0, mean_m: [24200.0, 13900.0], covariance_m2: [[4.489e+07, -3.33e+06], [-3.33e+06, 5.041e+07]]}
    - key_frames:
        - {time_s: 0.0, mean_m: [58600.0, 17400.0], covariance_m2: [[6.084e+07, -1.934e+07], [-1.934e+07, 3.844e+07]]}
        - {time_s: 32400.0, mean_m: [55200.0, 19800.0], covariance_m2: [[3.844e+07, 1.934e+07], [1.934e+07, 6.084e+07]]}
    - key_frames:
        - {time_s: 0.0, mean_m: [83500.0, 12100.0], covariance_m2: [[5.329e+07, 1.108e+07], [1.108e+07, 4.761e+07]]}
        - {time_s: 32400.0, mean_m: [80500.0, 18400.0], covariance_m2: [[4.761e+07, -1.108e+07], [-1.108e+07, 5.329e+07]]}
    - key_frames:
        - {time_s: 0.0, mean_m: [6600.0, 42900.0], covariance_m2: [[5.776e+07, -1.521e+07], [-1.521e+07, 7.569e+07]]}
        - {time_s: 32400.0, mean_m: [4500.0, 36400.0], covariance_m2: [[7.569e+07, 1.521e+07], [1.521e+07, 5.776e+07]]}
    - key_frames:
        - {time_s: 0.0, mean_m: [35100.0, 39600.0], covariance_m2: [[3.481e+07, 6.366e+06], [6.366e+06, 6.889e+07]]}
        - {time_s: 32400.0, mean_m: [38900.0, 43200.0], covariance_m2: [[6.889e+07, -6.366e+06], [-6.366e+06, 3.481e+07]]}
    - key_frames:
        - {time_s: 0.0, mean_m: [58100.0, 43800.0], covariance_m2: [[7.225e+07, 1.285e+07], [1.285e+07, 2.916e+07]]}
        - {time_s: 32400.0, mean_m: [56900.0, 48000.0], covariance_m2: [[2.916e+07, -1.285e+07], [-1.285e+07, 7.225e+07]]}
    - key_frames:
        - {time_s: 0.0, mean_m: [77700.0, 41100.0], covariance_m2: [[3.844e+07, -9.486e+06], [-9.486e+06, 7.225e+07]]}
        - {time_s: 32400.0, mean_m: [72000.0, 44300.0], covariance_m2: [[7.225e+07, 9.486e+06], [9.486e+06, 3.844e+07]]}
    - key_frames:
        - {time_s: 0.0, mean_m: [11900.0, 68000.0], covariance_m2: [[3.249e+07, 9.12e+06], [9.12e+06, 6.4e+07]]}
        - {time_s: 32400.0, mean_m: [13700.0, 63100.0], covariance_m2: [[6.4e+07, -9.12e+06], [-9.12e+06, 3.249e+07]]}
    - key_frames:
        - {time_s: 0.0, mean_m: [34400.0, 72100.0], covariance_m2: [[3.249e+07, 5.073e+06], [5.073e+06, 7.921e+07]]}
        - {time_s: 32400.0, mean_m: [29700.0, 77700.0], covariance_m2: [[7.921e+07, -5.073e+06], [-5.073e+06, 3.249e+07]]}
    - key_frames:
        - {time_s: 0.0, mean_m: [57300.0, 72500.0], covariance_m2: [[2.704e+07, -1.115e+07], [-1.115e+07, 4.225e+07]]}
        - {time_s: 32400.0, mean_m: [61900.0, 77200.0], covariance_m2: [[4.225e+07, 1.115e+07], [1.115e+07, 2.704e+07]]}
    - key_frames:
        - {time_s: 0.0, mean_m: [75700.0, 66500.0], covariance_m2: [[3.844e+07, 1.215e+07], [1.215e+07, 4.9e+07]]}
        - {time_s: 32400.0, mean_m: [81400.0, 60500.0], covariance_m2: [[4.9e+07, -1.215e+07], [-1.215e+07, 3.844e+07]]}

optimizer:                     # NLP 10-12 by SLSQP
  random_starts: 4
  max_weight_change_per_step: null   # coupling: max |w_ik - w_i,k-1|, null for none
  joint_coupling: true         # with coupling: backward sweep and joint polish of all w_ik
  tolerance: 1.0e-10           # SLSQP ftol on P_t / P_t(uniform weights)
  max_iterations: 100          # SLSQP iterations per start
  enabled: true                # false: keep mixture.weights (equal if absent), as Sec. V does
  reachability: false          # true: f*(t_1) reachable from the deployment and f*(t_k+1) from
                               # f*(t_k) at fleet.speed_mps (mass transport, core/detection/)
  objective: paper             # paper: eq. 10, time-integrated P_t of f*; mission: of the fleet
                               # moving from its deployment to f* at fleet.speed_mps, choosing
                               # between the NLP's solution and each component held alone
  replan_period_s: null        # reachability or mission: solve again from the fleet state every
                               # this many s of simulated time, over the later t_k (a multiple of
                               # time.step_s and of the snapshot_period_s parameter); null: never

current:                       # ocean current, ground truth and the NN model of eq. 20
  source: synthetic            # synthetic or hfradar
  hidden_units: 20             # s
  training_grid: [25, 25]      # forecast samples along x and y over W
  training_interval_s: 1800.0  # forecast sampled every 30 min over [t_0, t_f]
  max_epochs: 400              # trainbr Levenberg-Marquardt epochs
  init_seed: 0                 # initial NN weights (Nguyen-Widrow)
  query_margin_m: 10000.0      # the service refuses points farther than this outside W
  query_margin_s: 3600.0       # ... and times farther than this outside the training data
  synthetic:                   # ground truth: shelf flow + M2 tide + eddies (core/ocean/), scenario seed
    mean_speed_mps: 0.27       # along-shelf current at the ROI centre
    mean_heading_deg: 215.0    # flows toward the south-west, clockwise from north
    mean_shear_fraction: 0.15  # and strengthens offshore by up to this fraction
    tide_major_mps: 0.08       # M2 tidal ellipse, semi-major axis
    tide_minor_mps: 0.03       # semi-minor axis (> 0: counter-clockwise)
    tide_heading_deg: 125.0    # major axis across the shelf
    tide_period_s: 44714.2     # M2, 12.42 h
    eddy_count: 3
    eddy_speed_mps: 0.06       # peak swirl speed
    eddy_radius_m: 18000.0     # radius of peak swirl
    eddy_drift_mps: 0.05       # down-shelf drift
  hfradar:                     # used when source is hfradar
    path: ''                   # totals as published (RU COOL/MARACOOS, HFRNet, ERDDAP; CF netCDF):
                               # a file, a directory, a glob or a list of them, relative to this
                               # file, or an OPeNDAP URL; hourly files are merged by their times
    gdop_max: 1.25             # HFRNet: cells with sqrt(DOPx^2 + DOPy^2) above this are masked
    max_uncertainty: 0.6       # RU COOL: cells with u_err or v_err above this are masked
    max_fill_m: 10000.0        # nearest-cell fill spreads a value this far; beyond, zero current
    min_known_fraction: 0.5    # a time is used only if this share of W is within max_fill_m
    max_time_gap_s: 3600.0     # the times used must leave no longer stretch of [t_0, t_f] bare
                               # t_0 is time.start_utc, or the file's first time when that is null

planner:                       # potential of eq. 21
  mode: pdf                    # pdf (eqs. 13-22), or a baseline (core.evaluation.baselines):
                               # static (station keeping) or lloyd (density-weighted Voronoi)
  baseline_time_constant_s: 300.0  # baselines: speed = min(V, distance to goal / this)
  lloyd_cell_m: 1000.0         # lloyd: grid of the Voronoi cells and f*-weighted centroids
  attraction_weight: 1.0       # w_f
  energy_weight: 1.0           # w_E
  repulsion_gain: 200.0        # eta
  auv_influence_m: 10000.0     # rho_0 between AUVs
  obstacle_influence_m: 5000.0 # rho_0 from obstacles and the ROI boundary
  auv_radius_m: 50.0           # grows obstacles into C-obstacles
  attraction: goals            # paper: eq. 15 alone (vanishes a few sigma from the modes);
                               # log_density: eq. 15 plus a pull along grad log pi beyond;
                               # goals: eq. 15 plus a pull to a goal picked from f* per AUV
  far_field_pull: 2.0          # pull of the far field (log_density, goals), U per km
  goals:                       # goals attraction (core.planning.goals)
    cell_m: 1000.0             # grid of the maxima of f*
    exclusion_m: 5000.0        # each goal cuts a disk of this radius out of f* (eq. 14)
    clearance_m: 5000.0        # goals keep this far from known obstacles and the ROI walls
    arrival_m: 1000.0          # the pull to the goal falls off linearly inside this
  # Units (core.planning.potential): lengths in km, PDF x ROI area, current / fleet speed.
  cutout: smooth               # eq. 14 cut-out: hard (the paper's) or smooth (ramp beyond r)
  cutout_smoothing_m: 5000.0   # smooth: L ramps from 0 at r to 1 at r + this
  current_horizon_s: 600.0     # the current is fetched for this long ahead, on a space-time grid
  current_grid_points: 5       # per axis of that grid (the box is what the AUV can reach)
  escape:                      # local minima (core.planning.local_minima)
    window_steps: 600          # sliding window of the stuck detector [steps]
    progress_ratio: 0.25       # net displacement / path length below this: no progress
    opposition_ratio: 0.25     # obstacle force opposing the PDF pull, relative to it
    station_tolerance: 0.5     # |grad log f*| r below this: on station at a mode, not stuck
    fill_cell_m: 1000.0        # grid of the best-first filling of the trap's basin
    fill_radius_m: 30000.0     # half-width of that grid
    escape_gain: 2.0           # pull along the filling path, relative to the trap's PDF pull
    kick_steps: 120            # random-walk kick when no exit is found or grad U vanishes
  max_course_change_deg: 90.0  # outside escapes the commanded course turns at most this much
                               # from one step to the next; null: eq. 22's heading as it comes
  loiter:                      # station keeping at constant speed (pdf_planner.core.loiter)
    enabled: true              # false: eq. 22 on station too (the AUV circles the equilibrium)
    radius_m: 500.0            # circle around the station point once the AUV holds station
    centre_speed_mps: 0.25     # the station point follows eq. 21's equilibrium this fast
    exit_distance_m: 2000.0    # farther than this from the station point: eq. 22 again

vehicle:                       # 3-DOF AUV of eq. 1, REMUS-100-like (Prestero 2001), and its autopilot
  mass_kg: 30.5                # m (1.33 m long, 0.19 m diameter)
  added_mass_surge_kg: 0.93    # -X_udot
  added_mass_sway_kg: 35.5     # -Y_vdot
  yaw_inertia_kgm2: 3.45       # I_z
  added_yaw_inertia_kgm2: 4.88 # -N_rdot
  damping_surge_linear_nspm: 1.0       # X_u [N/(m/s)]
  damping_sway_linear_nspm: 57.0       # Y_v [N/(m/s)] (Prestero's Y_uv at 2 m/s)
  damping_yaw_linear_nmsprad: 12.3     # N_r [N m/(rad/s)] (Prestero's N_ur at 2 m/s)
  damping_surge_quadratic_kgpm: 1.62   # X_u|u| [N/(m/s)^2]
  damping_sway_quadratic_kgpm: 130.0   # Y_v|v| [N/(m/s)^2] (cross-flow drag)
  damping_yaw_quadratic_kgm2: 9.5      # N_r|r| [N m/(rad/s)^2] (cross-flow drag)
  thrust_max_n: 17.6                   # 3.0 m/s through the water at full thrust
  thrust_reverse_max_n: 5.0            # astern thrust limit [N]
  rudder_max_deg: 15.0                 # rudder deflection limit
  rudder_lift_coefficient_kgprad: 9.64 # Y_uu delta [N/((m/s)^2 rad)]
  rudder_lever_arm_m: 0.64             # fins aft of the CG (N_uu delta = 6.17)
  speed_kp_nspm: 15.0                  # SOG PID [N/(m/s)]
  speed_ki_npm: 2.0                    # [N/m]
  speed_kd_ns2pm: 2.0                  # [N/(m/s^2)]
  course_kp: 0.5                       # COG PID [rad rudder / rad]
  course_ki_ps: 0.005                  # [1/s]
  course_kd_s: 0.25                    # on the yaw rate [s]
  course_blend_speed_mps: 1.0          # below this surge the COG is blended to the heading
  max_substep_s: 0.5                   # internal sub-step: autopilot at 2 Hz, 2 per t_s
  max_turn_rate_deg_s: 5.0             # the autopilot's yaw-rate limit (the rudder bounded to
                                       # hold it): r_max of the REMUS 100 heading autopilot in
                                       # Fossen's Python Vehicle Simulator (remus100.py, after
                                       # his Handbook of Marine Craft Hydrodynamics and Motion
                                       # Control, 2nd ed., 2021); null: the rudder limit alone
                                       # (about 22 deg/s at 2 m/s)
