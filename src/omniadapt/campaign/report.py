"""Campaign report (placeholder while the seam lands)."""


def write_report(out_dir):
    raise NotImplementedError
