# One contact situation of a task: its name and the basic contacts that hold in it.

string name                 # situation name, as in the task file
string[] contacts           # names of its basic contacts (empty: no contact)
