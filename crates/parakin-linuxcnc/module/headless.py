#!/usr/bin/python3
"""The headless display of `parakin linuxcnc run`: LinuxCNC starts it as its [DISPLAY] (with
`-ini FILE`); it homes the machine, switches to auto, runs the program, records every servo
period from the `sampler` stream (full doubles) and exits. Its inputs come from the environment:

  PARAKIN_PROGRAM  the G-code program to run (absolute path)
  PARAKIN_RECORD   the file the samples go to (one line a servo period, comma-separated)
  PARAKIN_RESULT   a file that gets `ok` or the one-line reason the run failed
  PARAKIN_FAULT    optional `JOINT:STEP_DEG@T_S`: a step on that joint's feedback T_S seconds
                   after the program starts (the sim's loopback adds it)
  PARAKIN_TIMEOUT  seconds the program may take (default 600)

It needs /usr/bin/python3, whose `linuxcnc` and `hal` modules LinuxCNC installs.
"""
import os
import sys
import time

import hal
import linuxcnc

CFG = "ffffffffffffffffss"  # as the config's `loadrt sampler cfg=`


def main():
    program = os.environ["PARAKIN_PROGRAM"]
    record = os.environ["PARAKIN_RECORD"]
    result = os.environ["PARAKIN_RESULT"]
    timeout = float(os.environ.get("PARAKIN_TIMEOUT", "600"))
    fault = os.environ.get("PARAKIN_FAULT", "")
    c, s, e = linuxcnc.command(), linuxcnc.stat(), linuxcnc.error_channel()
    comp = hal.component("parakin-recorder")
    stream = hal.stream(comp, hal.sampler_base, CFG)
    comp.ready()
    out = open(record, "w")

    def drain():
        while True:
            row = stream.read()
            if row is None:
                return
            out.write(",".join(repr(v) for v in row) + "\n")

    def fail(why):
        drain()
        out.close()
        open(result, "w").write(why + "\n")
        print("parakin-headless: error: " + why, file=sys.stderr)
        sys.exit(1)

    def wait(what, cond, seconds):
        t0 = time.time()
        while True:
            s.poll()
            drain()
            err = e.poll()
            if err and err[0] in (linuxcnc.OPERATOR_ERROR, linuxcnc.NML_ERROR):
                fail("LinuxCNC: " + err[1].strip())
            if cond():
                return
            if time.time() - t0 > seconds:
                fail("LinuxCNC did not " + what + " within %g s" % seconds)
            time.sleep(0.005)

    c.state(linuxcnc.STATE_ESTOP_RESET)
    c.state(linuxcnc.STATE_ON)
    wait("switch on", lambda: s.task_state == linuxcnc.STATE_ON, 20)
    c.home(-1)
    wait("home its joints", lambda: all(s.homed[: s.joints]), 60)
    c.mode(linuxcnc.MODE_AUTO)
    wait("switch to auto", lambda: s.task_mode == linuxcnc.MODE_AUTO, 20)
    c.program_open(program)
    wait("open the program", lambda: True, 1)
    if fault:
        joint, rest = fault.split(":")
        step, at = rest.split("@")
        now = hal.get_value("parakinkins.time")
        hal.set_p("parakinkins.fault-step", repr(float(step)))
        hal.set_p("parakinkins.fault-at", repr(now + float(at)))
        hal.set_p("parakinkins.fault-joint", str(int(joint)))
    c.auto(linuxcnc.AUTO_RUN, 0)
    wait("start the program", lambda: s.interp_state != linuxcnc.INTERP_IDLE, 20)
    wait("run the program to its end", lambda: s.interp_state == linuxcnc.INTERP_IDLE and s.queue == 0, timeout)
    if s.task_mode != linuxcnc.MODE_AUTO or s.task_state != linuxcnc.STATE_ON:
        fail("the program stopped before its end (the machine left auto or was switched off)")
    time.sleep(0.05)
    drain()
    out.close()
    open(result, "w").write("ok\n")


if __name__ == "__main__":
    main()
