"""Run the sensitivity study and write studies/SENSITIVITY.md (about 10 s on the fast path)."""

from pathlib import Path

from omniadapt.analysis.sensitivity import report, run_study

if __name__ == "__main__":
    study = run_study()
    out = Path(__file__).with_name("SENSITIVITY.md")
    out.write_text(report(study))
    print(f"eps = {study['eps']:g}, Gamma_a = {study['Gamma_a']:g}, Gamma_theta = {study['Gamma_theta']:g}")
    print(f"wrote {out}")
