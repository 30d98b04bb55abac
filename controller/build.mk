# Controller core: portable C99 + libm, built into one shared library (loaded by
# controller/core.py through ctypes); its native benchmark is built by cosim/bench/build.mk.
# FMU builds compile the same sources in: $(CONTROLLER_CORE_SRC) with -I$(CONTROLLER_INCLUDE)
# and $(CONTROLLER_OPTIMISATION).
CONTROLLER_INCLUDE := controller/include
# -O3 after CFLAGS_C99's -O2 (portable: no -march, no -ffast-math, so NaN checks hold and
# results equal -O2's bit for bit): 19 % fewer instructions per control period (callgrind).
# -fno-math-errno: sqrt does not set errno (the core never reads it; results, NaN and Inf
# unchanged), so the IK's loop over the legs, which takes sqrt, vectorises (SSE2).
CONTROLLER_OPTIMISATION := -O3 -fno-math-errno
CONTROLLER_CORE_SRC := $(sort $(wildcard controller/src/*.c))
CONTROLLER_HEADERS := $(wildcard $(CONTROLLER_INCLUDE)/rss6/*.h)
CONTROLLER_LIB := $(BUILD)/lib/librss6ctl.so

$(CONTROLLER_LIB): $(CONTROLLER_CORE_SRC) $(CONTROLLER_HEADERS) controller/build.mk
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_C99) $(CONTROLLER_OPTIMISATION) -I$(CONTROLLER_INCLUDE) -shared -o $@ $(CONTROLLER_CORE_SRC) -lm

BUILD_TARGETS += $(CONTROLLER_LIB)
