# The contact situations compatible with one measured wrench (or a run of equal results).
#
# Published by contact_state_estimator on `contact_situations`, one per classified
# input sample (or, with output.mode on_change, one per change of the compatible set).
# Situation names are those of the task file; the full list, in order, is on the
# node's `~/task` topic (contact_state_msgs/TaskDescription).

std_msgs/Header header      # stamp and frame_id copied from the (latest) input wrench
string task                 # task name
string[] compatible         # compatible situations, in task-file order
string[] minimal            # the compatible situations that have no compatible proper sub-situation in the task
bool uninformative          # true when the resolution box contains the zero wrench (every situation is compatible)
float64[3] wrench           # the classified (fx N, fy N, tau N*m) in the task frame, bias removed; torque about the task origin
uint32 samples              # consecutive input samples this result stands for (1 unless publishing on change)
