# The benchmarks' native loops (`rss6 bench core`, `rss6 bench bus`): each links the C it
# measures, with the flags of that C's own build (controller/build.mk, fmus/bus/build.mk,
# which the Makefile includes before this file).
CONTROLLER_BENCH := $(BUILD)/bin/rss6_bench_core
DXL_BENCH := $(BUILD)/bin/dxl_bench_codec

$(CONTROLLER_BENCH): cosim/bench/core.c $(CONTROLLER_CORE_SRC) $(CONTROLLER_HEADERS) cosim/bench/build.mk
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_C99) $(CONTROLLER_OPTIMISATION) -I$(CONTROLLER_INCLUDE) -o $@ cosim/bench/core.c $(CONTROLLER_CORE_SRC) -lm

$(DXL_BENCH): cosim/bench/bus_codec.c fmus/bus/dxl_protocol1.c fmus/bus/dxl_protocol1.h cosim/bench/build.mk
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_C99) -Ifmus/bus -o $@ cosim/bench/bus_codec.c fmus/bus/dxl_protocol1.c

BUILD_TARGETS += $(CONTROLLER_BENCH) $(DXL_BENCH)
