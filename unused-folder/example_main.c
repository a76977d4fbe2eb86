/* example_main.c: the shape of a sampled control loop around the exported controller. It runs on a desktop as
 * it is (the sensor and motor functions below are stand-ins); on a robot, replace them with your drivers and
 * call one tick per timer interrupt.
 *
 *   cc -std=c99 -O2 example_main.c oa_controller.c -lm -o example && ./example
 */
#include <math.h>
#include <stdio.h>

#include "oa_controller.h"

#define T_SAMPLE 1e-3 /* s: your loop's period (omniadapt's default sample time): simulate the controller at it */

/* Stand-in trajectory: the Section IV circle xi_d = (0.5 cos 0.2t, 0.5 sin 0.2t, 0). */
static void trajectory(double t, double ref[9])
{
    double c = cos(0.2 * t), s = sin(0.2 * t);
    double r[9] = {0.5 * c, 0.5 * s, 0.0, -0.1 * s, 0.1 * c, 0.0, -0.02 * c, -0.02 * s, 0.0};
    int k;
    for (k = 0; k < 9; ++k) ref[k] = r[k];
}

/* Stand-in sensor: the robot sits 2 cm off the trajectory. Replace with your pose estimator. */
static void read_state(double t, double x[6])
{
    double ref[9];
    int k;
    trajectory(t, ref);
    for (k = 0; k < 6; ++k) x[k] = ref[k] + (k < 2 ? 0.02 : 0.0);
}

/* Stand-in actuator: replace with your motor driver (clip to the supply voltage there). */
static void write_voltages(const double u[OA_NU])
{
    (void)u;
}

int main(void)
{
    oa_params p;
    oa_state s;
    double x[6], ref[9], u[OA_NU] = {0.0};
    long k;
    int i, finite = 1;

    oa_default_params(&p);
    oa_init(&p, &s);
    for (k = 0; k < 1000; ++k) { /* on a robot: one iteration per T_SAMPLE timer tick */
        double t = k * T_SAMPLE;
        read_state(t, x);
        trajectory(t, ref);
        oa_output(&p, &s, t, x, ref, u);
        write_voltages(u);
        oa_update(&p, &s, t, x, ref, T_SAMPLE);
    }
    printf("after %g s: u = [", k * T_SAMPLE);
    for (i = 0; i < OA_NU; ++i) printf(i ? ", %.6g" : "%.6g", u[i]);
    printf("] V, a_hat = [");
    for (i = 0; i < OA_NU; ++i) printf(i ? ", %.6g" : "%.6g", s.xc[OA_A_HAT + i]);
    printf("]\n");
    for (i = 0; i < OA_NU; ++i) finite = finite && isfinite(u[i]);
    return finite ? 0 : 1;
}
