# The whole universe of contact situations of the task in force.
#
# Published by contact_state_estimator on `~/task` with transient-local durability
# whenever the task is loaded or changed, so that a late subscriber receives it too.

std_msgs/Header header              # stamp: when the task was loaded; frame_id: the task frame
string task                         # task name
string source                       # the task file it was loaded from
string[] basic_contacts             # basic contact names, in task-file order
SituationDescription[] situations   # the situations, in task-file order (the order of every list of situations)
