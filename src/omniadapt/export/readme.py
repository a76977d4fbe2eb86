"""The README.md written beside an exported controller."""

from __future__ import annotations

import textwrap

import numpy as np

from ..controllers.robust import PROJECTION_BAND
from .c_source import rename


def _value(field) -> str:
    """Compact text for a table cell: a number, diag(...) for a diagonal square matrix, else a list."""
    v = np.asarray(field.values, dtype=float)
    if np.all(np.isinf(v)) and np.all(v == v[0]):  # an absent box
        return f"{'-' if v[0] < 0 else ''}INFINITY (no box)"
    if v.size == 1:
        return f"{v[0]:.6g}"
    n = field.row  # values per row: a matrix's side when it is square
    if n > 1 and v.size == n * n and np.count_nonzero(v.reshape(n, n) - np.diag(np.diag(v.reshape(n, n)))) == 0:
        return "diag(" + ", ".join(f"{d:.6g}" for d in np.diag(v.reshape(n, n))) + ")"
    return "[" + ", ".join(f"{d:.6g}" for d in v) + "]"


def readme(law, fields, state_names, prefix: str, source: str, command: str, version: str, estimator=None) -> str:
    """Markdown: the files, how to build and call them, the state order and the exported parameter values, and
    the state estimator's section when ``estimator`` (an ``export.estimator.EstimatorExport``) is exported."""
    params = "\n".join(f"| `{f.name}` | {_value(f)} | {f.doc} |" for f in fields)
    states = "\n".join(f"| {i} | `{n}` |" for i, n in enumerate(state_names))
    singular = ""
    if law.kind == "pure_adaptive":
        singular = ("\n**This is the singular baseline of the paper's Fig. 5.** `oa_output` divides by "
                    "(H S)_i a_hat_i, which crosses zero during ordinary tracking: it then returns huge, inf or nan "
                    "voltages, never a clipped value. Check `isfinite(u[i])` before driving motors.\n")
    options = _robust_section(fields, law) if any(f.name == "sigma" for f in fields) else ""
    est_source = " oa_estimator.c" if estimator is not None else ""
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
    cc -std=c99 -O2 example_main.c oa_controller.c{est_source} -lm -o example && ./example

## Use

    oa_params p;  oa_state s;  double x[6], ref[9], u[OA_NU];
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
{options}{_estimator_section(estimator) if estimator is not None else ""}"""
    return rename(text, prefix)


def _robust_section(fields, law) -> str:
    """The robust adaptation options (ERRATA 15): what is on, the order, the projection, the +-INFINITY rule."""
    v = {f.name: f.values for f in fields}
    on = [name for name, active in (
        ("dead zone", v["deadzone"][0] != 0.0), ("leakage sigma", v["sigma"][0] > 0.0),
        ("theta_hat box", np.all(np.isfinite(v["theta_lower"]))), ("a_hat box", np.all(np.isfinite(v["a_lower"]))))
        if active]
    floor = ("max(`a_lower[i]`, `a_min`): the law's own a_min is the floor of the box (with no a_hat box,\n"
             "a_hat is still kept above a_min)" if "a_min" in v else "`a_lower[i]`")
    return f"""
## Robust adaptation (ERRATA 15)

This controller uses the robust adaptation options of `omniadapt.controllers.robust` (where they are defined
and derived from V of (31)); on in this export: {", ".join(on)}. The C mirrors the compiled kernel
(`fast/kernels._robust_rates`, `controller_project`) that omniadapt's sampled mode runs. The update laws (30),
tau, become

    r = Proj(c(S) (tau - sigma Gamma (x_hat - x_hat0)))

- `sigma` > 0: leakage towards the initial estimates `theta_hat0`, `a_hat0` (the targets live in `oa_params`).
- `deadzone` = 1: c(S) = max(0, 1 - eps/||S||), i.e. adaptation with S_Delta = S - eps sat(S/eps), with the
  law's boundary layer `eps`; the estimates are frozen while ||S|| <= eps.
- Proj, the smooth (Lipschitz) projection: a rate pointing out of the box fades linearly to 0 over a band of
  {PROJECTION_BAND:g} x the box width inside each bound.

**Mode.** The C implements omniadapt's **sampled** mode (`simulate(..., mode="sampled")`; the continuous
mode's ODE solver has no C counterpart): `oa_update` takes the forward-Euler step `xc += dt * r`, with the rates
r above (smooth projection included), and then clips every estimate into its box (`AdaptiveLaw.project_state`):
theta_hat_j into [`theta_lower[j]`, `theta_upper[j]`], a_hat_i into [a_floor_i, `a_upper[i]`] with a_floor_i =
{floor}.
The clip is a comparison, so a nan stays nan (the caller sees a blow-up). `oa_output` never changes the state.

**Absent bounds are +-INFINITY** (`math.h`, which the header then includes): `theta_lower` = -INFINITY and
`theta_upper` = INFINITY mean no theta_hat box. A coordinate is projected only where both its bounds are
finite; the clip with an infinite bound does nothing. Every option is a member, so it can be switched at run
time: `sigma = 0`, `deadzone = 0` or bounds of +-INFINITY give exactly the law without that option. Keep a
box's bounds finite or infinite as a whole, and the initial estimates inside the box.
"""


def _estimator_section(ex) -> str:
    """The exported state estimator: its files, its call at each sample, what it reads, its parameters."""
    from .estimator import describe_estimator

    params = "\n".join(f"| `{f.name}` | {_value(f)} | {f.doc} |" for f in ex.fields)
    s = ex.sensing
    frames = (f"the pose sensor's frames ({s.pose_rate:g} Hz, latency {s.pose_latency:g} s = "
              f"{s.latency_samples(ex.sample_time)} samples)" if s.pose_rate is not None else "no pose sensor")
    gyro = "the IMU's yaw rate" if s.imu_std is not None else "no IMU (`gyro` is not read)"
    intro = textwrap.fill(
        f"`oa_estimator.h`, `oa_estimator.c`: the \"{ex.name}\" estimator of omniadapt's sensing chain "
        "(`omniadapt.simulation.sensing`), C99 with `math.h` only, no heap, no mutable globals. From the encoders "
        f"({s.encoder_cpr} counts per revolution), {frames} and {gyro}, it writes the `x` that `oa_output` reads: "
        f"{describe_estimator(ex)}.", width=115, break_on_hyphens=False)
    own = "process_std" if ex.name == "kalman" else "cutoff"
    return f"""
## State estimator `oa_estimator` ("{ex.name}")

{intro}

    oa_estimator_params ep;  oa_estimator_state es;
    oa_estimator_default_params(&ep);
    oa_estimator_init(&ep, &es, x0);       /* x0: the state at the first sample */
    every T = ep.T seconds, at t = k T, from k = 0:
        counts: the wheel encoders' counts (long[3]; any fixed origin, no wrap within a run)
        frame, age: the newest pose frame [x, y, theta] if one arrived since the last tick, with the samples
                    since its capture (0: this sample); else age = OA_NO_FRAME
        oa_estimator_update(&ep, &es, counts, frame, age, gyro, x);
        oa_output(&p, &s, t, x, ref, u);  ...  oa_update(&p, &s, t, x, ref, T);

One tick is one sample of omniadapt's sampled mode with `sensing = {{encoder_cpr, pose_rate, pose_latency,
imu_std, estimator = "{ex.name}", {own}}}` and no `delay_samples`: the pure delay, the frames' noise and the
gyro's bias are the robot's, not the firmware's, and are not exported. The tests feed the C the readings the
simulated chain took and hold its estimate to the chain's, sample by sample, and the C estimator with the C law
to the simulated loop's voltages.
`OA_EST_HISTORY` = {ex.history}: the past estimates kept for a frame's capture time.

| member | exported value | meaning |
|---|---|---|
{params}
"""
