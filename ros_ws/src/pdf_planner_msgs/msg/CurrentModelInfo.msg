# Identity of the ocean-current model (paper eq. 20) that the current_field node serves, latched.

string model_id                      # content hash of the model's weights
uint32 version                       # increments each time the node (re)loads or retrains a model
string data_source                   # what it was trained on (synthetic field seed, netCDF path)
string trained_at                    # ISO 8601 UTC time of training
uint32 hidden_units                  # s, the number of sigmoids in the hidden layer
float64 training_rmse                # [m/s] RMS error on the training samples
float64 effective_parameters         # gamma of Bayesian regularization (trainbr)
float64 time_min_s                   # [s] earliest time of the training data
float64 time_max_s                   # [s] latest time of the training data

# The network itself (eq. 20 on mapminmax-normalized inputs and outputs), so that a recorded
# bag can evaluate the current the planners were given. Row-major; s = hidden_units.
float64[] w1                         # (s, 3) hidden-layer weights on normalized [x, y, t]
float64[] b1                         # (s,) hidden-layer biases
float64[] w2                         # (2, s) output-layer weights
float64[] b2                         # (2,) output-layer biases
float64[3] input_min                 # [m, m, s] normalization range of x, y, t
float64[3] input_max
float64[2] target_min                # [m/s] normalization range of u, v
float64[2] target_max
