"""The one exception a user of the library needs to catch."""


class TaskError(ValueError):
    """An invalid task file, task definition or resolution epsilon.

    The message names the file (when there is one), the key path and the
    offending value.
    """


class BagError(ValueError):
    """A bag that cannot be used, with a message naming it and why."""


class InputError(ValueError):
    """An input file (CSV, labels, ...) that cannot be used, with a message naming it, the line and why."""
