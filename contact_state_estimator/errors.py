"""The exceptions a user of the library catches, and how their messages show values."""


class TaskError(ValueError):
    """An invalid task file, task definition or resolution epsilon.

    The message names the file (when there is one), the key path and the
    offending value.
    """


class BagError(ValueError):
    """A bag that cannot be used, with a message naming it and why."""


class InputError(ValueError):
    """An input file (CSV, labels, ...) that cannot be used, with a message naming it, the line and why."""


#: Longest rendering of a value inside an error message.
SHOWN_MAX = 120


def shown(value: object) -> str:
    """``value`` as an error message shows it: numpy scalars and arrays as plain Python, long texts cut."""
    item = getattr(value, 'tolist', None)   # numpy scalars and arrays; array('d') too
    if callable(item) and type(value).__module__ in ('numpy', 'array'):
        value = item()
    text = repr(value)
    return text if len(text) <= SHOWN_MAX else f'{text[:SHOWN_MAX]}... ({len(text)} characters)'
