"""The README.md written beside an exported controller."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .c_source import rename


def _value(values: Sequence[float]) -> str:
    """Compact text for a table cell: a number, diag(...) for a diagonal square matrix, else a list."""
    v = np.asarray(values, dtype=float)
    if v.size == 1:
        return f"{v[0]:.6g}"
    n = int(round(np.sqrt(v.size)))
    if v.size in (9, 49) and np.count_nonzero(v.reshape(n, n) - np.diag(np.diag(v.reshape(n, n)))) == 0:
        return "diag(" + ", ".join(f"{d:.6g}" for d in np.diag(v.reshape(n, n))) + ")"
    return "[" + ", ".join(f"{d:.6g}" for d in v) + "]"


def readme(law, fields, state_names, prefix: str, source: str, command: str, version: str) -> str:
    """Markdown: the files, how to build and call them, the state order and the exported parameter values."""
    params = "\n".join(f"| `{f.name}` | {_value(f.values)} | {f.doc} |" for f in fields)
    states = "\n".join(f"| {i} | `{n}` |" for i, n in enumerate(state_names))
    singular = ""
    if law.kind == "pure_adaptive":
        singular = ("\n**This is the singular baseline of the paper's Fig. 5.** `oa_output` divides by "
                    "(H S)_i a_hat_i, which crosses zero during ordinary tracking: it then returns huge, inf or nan "
                    "voltages, never a clipped value. Check `isfinite(u[i])` before driving motors.\n")
    text = f"""# oa_controller: {law.name} in dependency-free C99

Exported by omniadapt {version}. {source}

Regenerate (do not edit by hand): `{command}`
{singular}
## Files

- `oa_controller.h`, `oa_controller.c`: the controller. C99, `math.h` only, no heap, no mutable globals;
  all working memory is the caller's `oa_state`. Compiles with `-std=c99 -Wall -Wextra -Werror -pedantic`.
- `example_main.c`: the shape of a sampled loop, runnable on a desktop with stand-in sensor and motor functions.

## Build

    cc -std=c99 -O2 -c oa_controller.c                                  # into your firmware
    cc -std=c99 -O2 example_main.c oa_controller.c -lm -o example && ./example

## Use

    oa_params p;  oa_state s;  double x[6], ref[9], u[3];
    oa_default_params(&p);                 /* or: static const oa_params p = OA_DEFAULTS; */
    oa_init(&p, &s);                       /* xc = [theta_hat0, a_hat0] */
    every T seconds, at t = k T:
        read x = [x, y, theta, x_dot, y_dot, theta_dot]        (world frame, m, rad, m/s, rad/s)
        ref = [xi_d, xi_d_dot, xi_d_ddot] of your trajectory at t
        oa_output(&p, &s, t, x, ref, u);   /* wheel voltages [V], s unchanged */
        apply u to the motors (zero-order hold until the next tick)
        oa_update(&p, &s, t, x, ref, T);   /* xc += T dxc/dt, then the projection */

`oa_output` followed by `oa_update` with the same arguments is exactly one sample of omniadapt's sampled mode
(`simulate(..., mode="sampled", sample_time=T)`): u from the measurement, then a forward-Euler step of the
estimates. Integrating the estimates faster than they change matters: simulate your sample time first.

## Controller state `oa_state.xc` (`OA_NXC` = {len(state_names)})

| index | name |
|---|---|
{states}

## Parameters `oa_params` (what the controller knows: nothing of the true robot)

| member | exported value | meaning |
|---|---|---|
{params}

Matrices are row-major. Changing a value in `oa_params` at run time is allowed (e.g. gain scheduling).
"""
    return rename(text, prefix)
