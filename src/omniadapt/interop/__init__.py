"""Bridges to other tools: :mod:`omniadapt.interop.control` wraps robots and controllers as python-control
systems (optional extra ``omniadapt[control]``)."""
