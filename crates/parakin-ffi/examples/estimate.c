/* Estimates poses along a trajectory through parakin's C interface: the feedback estimator
 * (eq. 35, K = 10, Ts = 2 ms) and Newton's method on the drive angles of the shared circle motion
 * of the `paper` robot. Prints one line per sample: t, feedback x y psi, newton x y psi, with
 * every digit (%.17g), for the test that compares them with the Rust results.
 * Build: cc estimate.c -I../include -L<target>/debug -lparakin_ffi -lm -lpthread -ldl */
#include <math.h>
#include <stdio.h>
#include "parakin.h"

static void circle(double t, double pose[3]) {
    /* parakin::model::samples::circle_motion(robot, 0.08, 2.0, t) about the home (0.5, 0.5, 0) */
    pose[0] = 0.5 + 0.08 * (cos(2.0 * t) - 1.0);
    pose[1] = 0.5 + 0.08 * sin(2.0 * t);
    pose[2] = 0.2 * sin(0.7 * t);
}

int main(void) {
    ParakinRobot *robot = NULL;
    if (parakin_robot_builtin("paper", &robot) != PARAKIN_STATUS_OK) {
        fprintf(stderr, "robot: %s\n", parakin_last_error());
        return 1;
    }
    size_t n = parakin_robot_legs(robot);
    double gain = 10.0, q[8], x[3], fb[3], nw[3], start[3];
    ParakinEstimator *est = NULL;
    if (parakin_feedback_create(robot, 0.002, &gain, 1, &est) != PARAKIN_STATUS_OK) {
        fprintf(stderr, "feedback: %s\n", parakin_last_error());
        return 1;
    }
    /* A gain beyond the bound is refused with a message. */
    double too_big = 1000.0;
    ParakinEstimator *bad = NULL;
    if (parakin_feedback_create(robot, 0.002, &too_big, 1, &bad) != PARAKIN_STATUS_GAIN_OUT_OF_BOUNDS || bad != NULL) {
        fprintf(stderr, "the gain bound was not enforced\n");
        return 1;
    }
    circle(0.0, x);
    if (parakin_ik(robot, x, q) != PARAKIN_STATUS_OK) return 1;
    parakin_estimator_reset(est, x, q);
    start[0] = x[0]; start[1] = x[1]; start[2] = x[2];
    for (int k = 0; k <= 2000; k++) {
        double t = k * 0.002;
        circle(t, x);
        if (parakin_ik(robot, x, q) != PARAKIN_STATUS_OK) {
            fprintf(stderr, "ik: %s\n", parakin_last_error());
            return 1;
        }
        if (k == 0) {
            fb[0] = start[0]; fb[1] = start[1]; fb[2] = start[2];
        } else if (parakin_estimator_step(est, q, NULL, NULL, fb) != PARAKIN_STATUS_OK) {
            fprintf(stderr, "step: %s\n", parakin_last_error());
            return 1;
        }
        if (parakin_newton(robot, q, start, nw, NULL) != PARAKIN_STATUS_OK) {
            fprintf(stderr, "newton: %s\n", parakin_last_error());
            return 1;
        }
        start[0] = nw[0]; start[1] = nw[1]; start[2] = nw[2];
        printf("%.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", t, fb[0], fb[1], fb[2], nw[0], nw[1], nw[2]);
    }
    (void)n;
    parakin_estimator_free(est);
    parakin_robot_free(robot);
    return 0;
}
