"""Seeded random tasks and wrenches: re-exported from the library for the tests."""

from contact_state_estimator.tasks.synthetic import (  # noqa: F401
    KINDS,
    random_contact,
    random_region,
    random_task,
    random_wrenches,
)
