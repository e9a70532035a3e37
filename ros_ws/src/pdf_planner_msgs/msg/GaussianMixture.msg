# A snapshot of the goal PDF f*_x(x, t) of paper eq. 9: a Gaussian mixture whose components are
# truncated to the ROI W = [roi_x_min, roi_x_max] x [roi_y_min, roi_y_max] and renormalized there.
# All positions are in the local ROI frame (x east, y north) in metres.

builtin_interfaces/Time stamp        # simulated time t of the snapshot (the /clock time)
float64 time_s                       # [s] simulated time t of the snapshot, from t_0 = 0
float64 valid_until_s                # [s] time of the next snapshot: planners at t >= this wait for it
int32 collocation_index              # k of the collocation time t_k this snapshot is, -1 if interpolated
float64 roi_x_min                    # [m] ROI lower x bound (0 in the local frame)
float64 roi_x_max                    # [m] ROI upper x bound (L1)
float64 roi_y_min                    # [m] ROI lower y bound (0 in the local frame)
float64 roi_y_max                    # [m] ROI upper y bound (L2)
float64[] mean_x                     # [m] component means, x, one per component
float64[] mean_y                     # [m] component means, y
float64[] cov_xx                     # [m^2] component covariances (untruncated Gaussians), xx entry
float64[] cov_xy                     # [m^2] covariance xy (= yx) entry
float64[] cov_yy                     # [m^2] covariance yy entry
float64[] weights                    # [-] mixing proportions w_i(t), each in [0, 1], summing to 1
float64 track_detection_probability  # [-] P_t (eq. 8) of this mixture as optimized, NaN if unknown
float64 uniform_track_detection_probability  # [-] P_t with all weights equal, for comparison
