"""Run the long-horizon study and write studies/LONG_RUN.md, long_run.json and figures/ (a few minutes)."""

import json
import time
from pathlib import Path

from omniadapt.analysis.long_run import figures, json_safe, report, run_study

if __name__ == "__main__":
    here = Path(__file__).parent
    start = time.perf_counter()
    study = run_study(here.parent / "examples" / "figure_eight_saturated_noisy.toml")
    figures(study, here / "figures")
    (here / "LONG_RUN.md").write_text(report(study))
    (here / "long_run.json").write_text(json.dumps(json_safe(study), indent=1, default=float) + "\n")
    print(f"preset = {study['preset_name']} ({'strict' if study['strict'] else 'NONE strict: previous kept'}), "
          f"filter = {study['filter']['filter']}")
    print(f"wrote {here / 'LONG_RUN.md'} in {time.perf_counter() - start:.0f} s")
