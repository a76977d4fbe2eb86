"""The two implementations of the simulation loops, behind one interface.

Each backend module has ``run_sampled(plant, controller, reference, spec, rng) -> RawRun`` and
``run_continuous(plant, controller, reference, spec) -> RawRun``. :mod:`.numpy` is the readable reference and
runs anything that satisfies the contracts; :mod:`.numba` runs the registered kinds on compiled kernels and
says, through :func:`.numba.plan`, why it cannot run something else.
"""
