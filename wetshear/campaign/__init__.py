"""What to run: campaign files, their expansion into runs, run identity.

Public interface (used by ``wetshear.execution`` and ``wetshear.analysis``):

* :func:`load_campaign` (``expand.py``) — YAML file -> validated, expanded :class:`Campaign`;
* :func:`run_id` (``identity.py``) — the stable run identity;
* :func:`select_runs` (``select.py``) — ``--only 'Pstar=1,I<0.1'``;
* :class:`Campaign`, :class:`RunSpec`, rules (``spec.py``) — the objects exchanged.
"""

from wetshear.campaign.expand import load_campaign
from wetshear.campaign.identity import run_id
from wetshear.campaign.select import select_runs
from wetshear.campaign.spec import (
                                    Campaign,
                                    CheckpointRule,
                                    ExecutorSpec,
                                    RunSpec,
                                    SampleRule,
                                    StopRule,
)

__all__ = ["load_campaign", "run_id", "select_runs", "Campaign", "RunSpec", "StopRule",
           "SampleRule", "CheckpointRule", "ExecutorSpec"]
