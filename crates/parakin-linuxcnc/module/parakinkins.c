/* parakinkins: LinuxCNC kinematics for planar redundantly actuated parallel robots (parakin).
 *
 * The C half of the module: LinuxCNC's kinematics interface and a HAL component; the
 * mathematics is parakin's (the Rust static library of crates/parakin-linuxcnc, pk_* below).
 *
 *   loadrt parakinkins robot=/path/robot.toml period=1000000 counts=65536
 *
 * Units: the axes X, Y in millimetres of the robot's base frame and C (the platform's
 * orientation) in degrees; the joints 0..n-1 are the drives, angular, in degrees. Z (and any
 * other axis) is no joint's: a program's Z moves are followed by nothing.
 *
 * kinematicsInverse: the inverse kinematics; kinematicsForward: Newton's method on all joints
 * from the pose LinuxCNC passes in (least squares where they disagree); both return -1 where the
 * pose is out of reach or singular, never a made-up pose. KINEMATICS_BOTH.
 *
 * HAL (n joints):
 *   function parakinkins.fdi       once a servo period, after motion: the fault detection and
 *                                  isolation of the redundant drive on pins fb-0..fb-(n-1)
 *     pins in   parakinkins.fb-N         joint N's feedback [deg]
 *     pins out  parakinkins.x-est, y-est [mm], psi-est [deg]  the estimated pose
 *               parakinkins.residual     the joints' inconsistency [deg]
 *               parakinkins.status       parakin's status code (0 ok; 0x0B00000j joint j isolated;
 *                                        0x0C000000 inconsistent, no joint named)
 *               parakinkins.fault        the detector is flagged (isolated or inconsistent)
 *               parakinkins.isolated-joint  the isolated joint, counted from 1 (0: none)
 *   function parakinkins.loopback  the simulated machine: feedback = command, with an optional
 *                                  step on one joint
 *     pins in   parakinkins.cmd-N [deg];  out  parakinkins.sim-fb-N [deg]
 *     pins in   parakinkins.fault-joint (s32, from 1; 0 none), fault-step [deg], fault-at [s]
 *     pins out  parakinkins.time [s]     the time since the module's first period
 */

#include "rtapi.h"
#include "rtapi_app.h"
#include "rtapi_string.h"
#include "hal.h"
#include "motion.h"
#include "kinematics.h"

MODULE_AUTHOR("parakin");
MODULE_DESCRIPTION("Kinematics and redundant-drive fault isolation of planar parallel robots (parakin)");
MODULE_LICENSE("GPL");

static char *robot = "paper";
RTAPI_MP_STRING(robot, "robot file (TOML) or built-in robot name");
static long period = 1000000;
RTAPI_MP_LONG(period, "servo period [ns] (the fault detector's prediction)");
static long counts = 65536;
RTAPI_MP_LONG(counts, "encoder counts a turn, for the fault threshold (0: ideal)");

/* the Rust half */
extern int pk_open(const char *robot, double period, unsigned long long counts, char *error, size_t len);
extern void pk_close(void);
extern int pk_home(double *world);
extern int pk_inverse(const double *world, double *joints);
extern int pk_forward(const double *joints, double *world);
extern int pk_fdi(const double *joints, double *world, double *residual, unsigned int *status, int *isolated);

#define MAX_LEGS 8

struct pins {
    hal_float_t *fb[MAX_LEGS];
    hal_float_t *x_est, *y_est, *psi_est, *residual;
    hal_s32_t *status, *isolated;
    hal_bit_t *fault;
    hal_float_t *cmd[MAX_LEGS], *sim_fb[MAX_LEGS];
    hal_s32_t *fault_joint;
    hal_float_t *fault_step, *fault_at, *time;
};

static struct pins *pins;
static int comp_id;
static int legs;
static double elapsed;

int kinematicsForward(const double *joints, EmcPose *pos, const KINEMATICS_FORWARD_FLAGS *fflags,
                      KINEMATICS_INVERSE_FLAGS *iflags)
{
    double w[3] = {pos->tran.x, pos->tran.y, pos->c};
    (void)fflags;
    (void)iflags;
    if (pk_forward(joints, w) != 0) return -1;
    /* the plane's coordinates; Z (which the configs carry so that programs with Z moves run)
       and the others are no joint's: left as LinuxCNC passed them */
    pos->tran.x = w[0];
    pos->tran.y = w[1];
    pos->c = w[2];
    return 0;
}

int kinematicsInverse(const EmcPose *pos, double *joints, const KINEMATICS_INVERSE_FLAGS *iflags,
                      KINEMATICS_FORWARD_FLAGS *fflags)
{
    double w[3] = {pos->tran.x, pos->tran.y, pos->c};
    (void)iflags;
    (void)fflags;
    return pk_inverse(w, joints) == 0 ? 0 : -1;
}

int kinematicsHome(EmcPose *world, double *joints, KINEMATICS_FORWARD_FLAGS *fflags,
                   KINEMATICS_INVERSE_FLAGS *iflags)
{
    double w[3];
    *fflags = 0;
    *iflags = 0;
    if (pk_home(w) != 0) return -1;
    world->tran.x = w[0];
    world->tran.y = w[1];
    world->tran.z = 0.0;
    world->a = world->b = 0.0;
    world->c = w[2];
    world->u = world->v = world->w = 0.0;
    return kinematicsInverse(world, joints, iflags, fflags);
}

KINEMATICS_TYPE kinematicsType(void) { return KINEMATICS_BOTH; }

const char *kinematicsGetName(void) { return "parakinkins"; }

KINS_NOT_SWITCHABLE
EXPORT_SYMBOL(kinematicsType);
EXPORT_SYMBOL(kinematicsForward);
EXPORT_SYMBOL(kinematicsInverse);
EXPORT_SYMBOL(kinematicsHome);
EXPORT_SYMBOL(kinematicsGetName);

static void fdi(void *arg, long p)
{
    double q[MAX_LEGS], w[3], residual;
    unsigned int status;
    int i, isolated;
    (void)arg;
    (void)p;
    for (i = 0; i < legs; i++) q[i] = *pins->fb[i];
    if (pk_fdi(q, w, &residual, &status, &isolated) != 0) {
        *pins->fault = 1;
        return;
    }
    *pins->x_est = w[0];
    *pins->y_est = w[1];
    *pins->psi_est = w[2];
    *pins->residual = residual;
    *pins->status = (hal_s32_t)status;
    *pins->isolated = isolated;
    *pins->fault = status != 0;
}

static void loopback(void *arg, long p)
{
    int i, j = *pins->fault_joint;
    (void)arg;
    for (i = 0; i < legs; i++) {
        double v = *pins->cmd[i];
        if (j == i + 1 && elapsed >= *pins->fault_at) v += *pins->fault_step;
        *pins->sim_fb[i] = v;
    }
    elapsed += p * 1e-9;
    *pins->time = elapsed;
}

int rtapi_app_main(void)
{
    char error[256];
    int i, r = 0;
    legs = pk_open(robot, period * 1e-9, (unsigned long long)(counts < 0 ? 0 : counts), error, sizeof error);
    if (legs < 0) {
        rtapi_print_msg(RTAPI_MSG_ERR, "%s\n", error);
        return -1;
    }
    if (legs > MAX_LEGS) {
        rtapi_print_msg(RTAPI_MSG_ERR, "parakinkins: %d legs, at most %d\n", legs, MAX_LEGS);
        pk_close();
        return -1;
    }
    comp_id = hal_init("parakinkins");
    if (comp_id < 0) return comp_id;
    pins = hal_malloc(sizeof *pins);
    if (!pins) goto fail;
    for (i = 0; i < legs; i++) {
        r |= hal_pin_float_newf(HAL_IN, &pins->fb[i], comp_id, "parakinkins.fb-%d", i);
        r |= hal_pin_float_newf(HAL_IN, &pins->cmd[i], comp_id, "parakinkins.cmd-%d", i);
        r |= hal_pin_float_newf(HAL_OUT, &pins->sim_fb[i], comp_id, "parakinkins.sim-fb-%d", i);
    }
    r |= hal_pin_float_newf(HAL_OUT, &pins->x_est, comp_id, "parakinkins.x-est");
    r |= hal_pin_float_newf(HAL_OUT, &pins->y_est, comp_id, "parakinkins.y-est");
    r |= hal_pin_float_newf(HAL_OUT, &pins->psi_est, comp_id, "parakinkins.psi-est");
    r |= hal_pin_float_newf(HAL_OUT, &pins->residual, comp_id, "parakinkins.residual");
    r |= hal_pin_s32_newf(HAL_OUT, &pins->status, comp_id, "parakinkins.status");
    r |= hal_pin_s32_newf(HAL_OUT, &pins->isolated, comp_id, "parakinkins.isolated-joint");
    r |= hal_pin_bit_newf(HAL_OUT, &pins->fault, comp_id, "parakinkins.fault");
    r |= hal_pin_s32_newf(HAL_IN, &pins->fault_joint, comp_id, "parakinkins.fault-joint");
    r |= hal_pin_float_newf(HAL_IN, &pins->fault_step, comp_id, "parakinkins.fault-step");
    r |= hal_pin_float_newf(HAL_IN, &pins->fault_at, comp_id, "parakinkins.fault-at");
    r |= hal_pin_float_newf(HAL_OUT, &pins->time, comp_id, "parakinkins.time");
    if (r) goto fail;
    r |= hal_export_funct("parakinkins.fdi", fdi, 0, 1, 0, comp_id);
    r |= hal_export_funct("parakinkins.loopback", loopback, 0, 1, 0, comp_id);
    if (r) goto fail;
    hal_ready(comp_id);
    return 0;
fail:
    rtapi_print_msg(RTAPI_MSG_ERR, "parakinkins: cannot make its HAL pins and functions\n");
    hal_exit(comp_id);
    pk_close();
    return -1;
}

void rtapi_app_exit(void)
{
    hal_exit(comp_id);
    pk_close();
}
