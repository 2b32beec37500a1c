# Builds parakinkins.so for LinuxCNC (uspace) from parakinkins.c and parakin's static library:
#   make PARAKIN_LIB=/path/to/libparakin_linuxcnc.a [install]
# (`parakin linuxcnc install` runs this.)
obj-m += parakinkins.o
parakinkins-objs := parakinkins_shim.o libparakin_linuxcnc.a
include /usr/share/linuxcnc/Makefile.modinc
