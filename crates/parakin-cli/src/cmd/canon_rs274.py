#!/usr/bin/python3
"""`parakin plan --interpreter rs274`: LinuxCNC's own interpreter (its Python module `gcode`)
reads the program, and a canon object prints its canonical machine commands at full precision,
one a line (the format of parakin's trajectory::gcode::canonical_segments). Positions in inches
with the work offsets applied, angles in degrees, feed rates in inches a minute.

Usage: INI_FILE_NAME=rs.ini /usr/bin/python3 canon_rs274.py PROGRAM PARAMETER_FILE
(the INI names the parameter file and the subroutine path). A program the interpreter refuses:
exit 1 and `line N: why` on stderr.
"""
import sys

import gcode
from rs274 import interpret


class Canon(interpret.Translated):
    def __init__(self, parameter_file):
        self.parameter_file = parameter_file
        self.line = 0
        self.refused = None

    def say(self, *words):
        print(" ".join(repr(w) if isinstance(w, float) else str(w) for w in words))

    def next_line(self, state):
        self.line = state.sequence_number

    def set_plane(self, plane):
        self.say("plane", plane)

    def set_feed_rate(self, rate):
        self.say("rate", float(rate))

    def straight_traverse_translated(self, x, y, z, a, b, c, u, v, w):
        self.say("rapid", self.line, x, y, z, a, b, c)

    def straight_feed_translated(self, x, y, z, a, b, c, u, v, w):
        self.say("feed", self.line, x, y, z, a, b, c)

    def arc_feed(self, x1, y1, cx, cy, rot, z1, a, b, c, u, v, w):
        ex, ey, ez, ea, eb, ec = self.rotate_and_translate(x1, y1, z1, a, b, c, u, v, w)[:6]
        ox, oy = self.rotate_and_translate(cx, cy, z1, a, b, c, u, v, w)[:2]
        self.say("arc", self.line, ex, ey, ox, oy, int(rot), ez, ea, eb, ec)

    def dwell(self, seconds):
        self.say("dwell", self.line, float(seconds))

    def rigid_tap(self, *args):
        self.refused = "G33.1 (rigid tapping) cannot be followed by a planar robot"

    def straight_probe(self, *args):
        self.refused = "G38 (probing) cannot be followed by a planar robot"

    def get_tool(self, index):
        # a tool table of tools without offsets: the robot has no tool length
        return (index, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0)

    def get_external_length_units(self):
        return 1.0  # a machine in millimetres

    def get_external_angular_units(self):
        return 1.0

    def get_axis_mask(self):
        return 0b111111111

    def get_block_delete(self):
        return False

    def check_abort(self):
        return False

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        # the interpreter's other calls (spindle, coolant, comments, tool changes, offsets of
        # tools): nothing the robot's path depends on
        return lambda *args: None


def main():
    program, parameters = sys.argv[1], sys.argv[2]
    canon = Canon(parameters)
    result, _ = gcode.parse(program, canon, "", "")
    if canon.refused:
        print("line %d: %s" % (canon.line, canon.refused), file=sys.stderr)
        sys.exit(1)
    if result > gcode.MIN_ERROR:
        # (the block it stopped in: the last one it began)
        print("line %d: %s" % (canon.line, gcode.strerror(result)), file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
