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
