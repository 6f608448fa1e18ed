"""One program for the whole station: paths in order, linking moves planned and checked, the
order chosen for the shortest linking time, one program per controller (``cadpath program``)."""

from __future__ import annotations

from cadpath.job.links import Link, plan_link
from cadpath.job.order import Order, best_order
from cadpath.job.plan import JobError, JobItem, JobPlan, plan_job
from cadpath.job.write import PROGRAM_FORMATS, write_program

__all__ = [
    "PROGRAM_FORMATS", "JobError", "JobItem", "JobPlan", "Link", "Order", "best_order", "plan_job", "plan_link",
    "write_program",
]  # fmt: skip
