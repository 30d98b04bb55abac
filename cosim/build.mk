# The master's C part: cosim/_fmi_calls, a CPython extension (per-step FMI get/set of one
# variable type, cosim/fmi_calls.c) imported by cosim/slave.py. Built against the venv's
# Python, next to the package (a plain ".so" suffix is an extension suffix CPython accepts).
COSIM_FMI_CALLS := cosim/_fmi_calls.so

$(COSIM_FMI_CALLS): cosim/fmi_calls.c cosim/build.mk $(STAMP)
	$(CC) $(CFLAGS_C99) -O2 -shared -I"$$($(PYTHON) -c 'import sysconfig; print(sysconfig.get_paths()["include"])')" -o $@ cosim/fmi_calls.c -lm

BUILD_TARGETS += $(COSIM_FMI_CALLS)
