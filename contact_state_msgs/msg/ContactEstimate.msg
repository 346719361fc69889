# The current contact situation: force, configuration and time fused (issue: current situation).
#
# Published by contact_state_estimator on `contact_estimate` with each ContactSituations
# result (same header, same output mode). The posterior is aligned with the situations of
# the node's `~/task` topic (contact_state_msgs/TaskDescription), in that order.

std_msgs/Header header          # stamp and frame_id copied from the (latest) input wrench
string task                     # task name
string estimate                 # the most probable situation; '' when no situation is compatible
                                #   with the sample (the fused set is empty; the note says so)
float64 probability             # its posterior probability (0 when estimate is '')
float64[] posterior             # every situation's posterior, in task-file order
float64 time_in_estimate        # s (input stamps) since the estimate last changed
string[] fused                  # the latest sample's compatible situations that its pose allows too
bool configuration_used         # true when a pose (not older than pose_timeout) filtered this sample
string note                     # '' when configuration was used and the estimate is in `fused`; else,
                                #   joined by '; ': why configuration was not used (no pose, a stale
                                #   pose, an unsolved or coarse cell, no geometry), and 'the estimate
                                #   is held through a short run of samples that rule it out' or
                                #   'no situation is compatible: no estimate'
uint32 samples                  # consecutive input samples this estimate stands for (1 unless on_change)
