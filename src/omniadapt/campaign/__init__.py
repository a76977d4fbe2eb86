"""Robustness campaigns: many uncertain robots, every controller on the same draws, a resumable store, a report.

- :func:`load_campaign` reads a campaign file (TOML; see ``omniadapt.campaign.spec``);
- :func:`run_campaign` runs it into ``DIR/campaign.sqlite`` (resumable, chunked, through an executor:
  ``omniadapt.campaign.executors``);
- :func:`open_store` reads a store back (``.runs()``, ``.to_dataframe()``, ``.to_xarray()``);
- :func:`write_report` writes ``report.html``, ``summary.json`` and the figures from the store alone;
- :func:`replay` runs one stored run again, bit for bit;
- :func:`sobol_indices` reads Sobol indices from a saltelli store (``omniadapt.campaign.sobol``);
- :func:`run_until` adds draws until a confidence rule holds (``omniadapt.campaign.until``);
- :func:`find_boundary` finds where a success rate crosses a target (``omniadapt.campaign.boundary``);
- :func:`tune` searches a controller's gains over the campaign's uncertainty (``omniadapt.campaign.tune``).
"""

from .boundary import find_boundary, success_curve, write_boundary_report
from .distributions import CampaignError
from .executors import ChunkJob, ChunkResult, LocalExecutor, error_result, run_chunk
from .replay import replay
from .report import write_report
from .runner import CampaignInterrupted, run_campaign
from .sobol import sobol_indices
from .spec import Campaign, Parameter, load_campaign, parse_campaign
from .store import CampaignStore, open_store
from .tune import tune
from .until import run_until

__all__ = [
    "Campaign",
    "CampaignError",
    "CampaignInterrupted",
    "CampaignStore",
    "ChunkJob",
    "ChunkResult",
    "LocalExecutor",
    "error_result",
    "find_boundary",
    "Parameter",
    "load_campaign",
    "open_store",
    "parse_campaign",
    "replay",
    "run_campaign",
    "run_chunk",
    "run_until",
    "sobol_indices",
    "success_curve",
    "tune",
    "write_boundary_report",
    "write_report",
]

