# The heading commands of one step from the planners in the simulator's process, each exactly as
# its planner published it on /auv_<id>/heading_command: the recorder's one message a step
# instead of one per AUV (the per-AUV topics stay, for every other reader).

builtin_interfaces/Time stamp        # simulated time t_k of the step the commands answer
uint64 step                          # simulation step index k
uint32[] auv_ids                     # the AUV of each command, in the order of payloads
uint32[] payload_ends                # where each command's payload ends in payloads [bytes]
uint8[] payloads                     # the HeadingCommand CDR payloads, back to back
