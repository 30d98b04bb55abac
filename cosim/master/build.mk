# The master's C part: cosim/master/_fmi_calls, a CPython extension (per-step FMI get/set of one
# variable type, cosim/master/fmi_calls.c) imported by cosim/master/slave.py. Built against the venv's
# Python, next to the package (a plain ".so" suffix is an extension suffix CPython accepts).
COSIM_FMI_CALLS := cosim/master/_fmi_calls.so

$(COSIM_FMI_CALLS): cosim/master/fmi_calls.c cosim/master/build.mk $(STAMP)
	$(CC) $(CFLAGS_C99) -O2 -shared -I"$$($(PYTHON) -c 'import sysconfig; print(sysconfig.get_paths()["include"])')" -o $@ cosim/master/fmi_calls.c -lm

BUILD_TARGETS += $(COSIM_FMI_CALLS)
