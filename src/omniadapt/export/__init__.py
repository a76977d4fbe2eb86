"""The adaptive laws as dependency-free C99, for microcontrollers and real-time loops.

``export_c(controller, out_dir, prefix="oa")`` (or ``omniadapt export-c``) writes ``oa_controller.h``,
``oa_controller.c``, ``example_main.c`` and a ``README.md`` with this interface::

    #define OA_NU 3      /* wheels */
    #define OA_NXC 10    /* 4 + 2 OA_NU */
    typedef struct { ...gains, geometry, bounds... } oa_params;   /* nothing of the true robot */
    typedef struct { double xc[OA_NXC]; } oa_state;               /* xc in the Python controller's order */
    void oa_default_params(oa_params *p);
    void oa_init(const oa_params *p, oa_state *s);
    void oa_output(const oa_params *p, const oa_state *s, double t, const double x[6], const double ref[9],
                   double u[OA_NU]);
    void oa_update(const oa_params *p, oa_state *s, double t, const double x[6], const double ref[9], double dt);

``x = [xi, xi_dot]``, ``ref = [xi_d, xi_d_dot, xi_d_ddot]``. ``oa_update`` is the sampled mode's step
xc += dt dxc/dt followed by the controller's projection (``simulate`` in ``mode="sampled"``). A prefix renames
every symbol and file consistently (``foo`` gives ``FOO_NXC``, ``foo_params``, ``foo_controller.h``).
Supported: SingularityFreeAdaptive, PureAdaptiveLinearizing (three wheels), CertaintyEquivalenceAdaptive and
SingularityFreeN (any wheel count; a general layout of ``Geometry.from_wheels`` is exported as ``H0``, the rows of
H(0)), exactly these classes; anything else, or an option the generator does not know set away from its default,
is refused.

The robust adaptation options of the three laws (``deadzone``, ``theta_bounds``, ``a_bounds``, ``sigma``; defined
in ``omniadapt.controllers.robust``) are exported in any combination. When one is on, ``oa_params`` gains the
members ``deadzone`` (1/0), ``sigma``, ``theta_lower/theta_upper[4 + N]``, ``a_lower/a_upper[N]`` (an absent box is
-INFINITY/INFINITY, so the header includes math.h) and, for the pure and CE laws, the dead zone's ``eps``; the
law's rates pass through one ``robust_rates`` (r = Proj(c(S)(tau - sigma Gamma (x_hat - x_hat0))), mirrored from
``fast/kernels._robust_rates``), and ``oa_update`` clips the estimates into their boxes after the Euler step
(``controller_project``; the CE and N-wheel laws' a_min is the floor of the a_hat box). With every option off
nothing of this is generated.

Why a hand-written template and not SymPy's C code printer
----------------------------------------------------------
The laws are short (a few dozen lines each), but their numerics are in the branches: the series of rho(z)/z below
``|z/delta| = 1e-3`` (ERRATA 7), max(||S||, eps) with its S = 0 case (ERRATA 9), the a_min projection, the division
the singular baseline must not hide. SymPy would print those as nested ternaries of a common-subexpression soup
that nobody can review against the paper, and it would choose the operation order -- which decides whether the C
agrees with the NumPy reference to round-off. The templates in ``c_source`` are plain C with the paper's
symbols and equation numbers, written in the operation order of the reference (``controllers/*.py``) and of the
compiled kernel that ``ControllerStep`` runs, so the tests can hold them to 1e-12. The only generated parts are
the parameter values (shortest round-trip decimal literals, so each double reads back exactly) and the law's
own members, body and projection, chosen from a table (``generate._LAWS``): an option of a law (e.g. a
dead zone) is one more member, one more fragment in that table.

With ``estimator=NAME, sensing=Sensing(...), sample_time=T`` (``omniadapt export-c --estimator NAME`` with a
scenario's ``[sensing]``), the export also holds the sensing chain's state estimator (``none``, ``alpha_beta``,
``complementary``, ``kalman``; ``omniadapt.export.estimator``) as ``oa_estimator.h`` and ``oa_estimator.c``::

    typedef struct { ...T, count_rad, r, H0_inv, use_frames, use_gyro, the estimator's gains... } oa_estimator_params;
    typedef struct { ...odometry, the estimate, the last OA_EST_HISTORY pose estimates... } oa_estimator_state;
    void oa_estimator_default_params(oa_estimator_params *p);
    void oa_estimator_init(const oa_estimator_params *p, oa_estimator_state *s, const double x0[6]);
    void oa_estimator_update(const oa_estimator_params *p, oa_estimator_state *s, const long counts[3],
                             const double frame[3], int frame_age, double gyro, double x[6]);

It turns what a robot's firmware has at a sample (the encoder counts, the newest pose frame and its age in samples
or ``OA_NO_FRAME``, the gyro's yaw rate) into the ``x`` that ``oa_output`` reads, in the chain's operation order.

Compiling and loading the export from Python (tests, benchmarks, hardware-in-the-loop checks):
``omniadapt.export.build.compile_shared``, ``omniadapt.export.build.CController`` and
``omniadapt.export.build.CEstimator``.
"""

from .generate import SUPPORTED_KINDS, Field, check_prefix, export_c, fields, generate_c, law_of

__all__ = ["SUPPORTED_KINDS", "Field", "check_prefix", "export_c", "fields", "generate_c", "law_of"]
