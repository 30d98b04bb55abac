# DynamixelBus.fmu (fmus/bus): the modelDescription.xml and the C variable header are
# generated from models/robot.toml, so start values always match the parameter file.
# Also: the codec as a shared library (ctypes tests); its native benchmark is built by
# cosim/bench/build.mk.
include fmus/common/fmu.mk

BUS_GEN := $(FMU_BUILD)/DynamixelBus.gen
BUS_SOURCES := fmus/bus/dxl_protocol1.c fmus/bus/bus_model.c fmus/bus/bus_sim.c \
               fmus/bus/serial_port.c fmus/bus/bus_fmu.c
BUS_HEADERS := $(wildcard fmus/bus/*.h)
DXL_CODEC_LIB := $(BUILD)/lib/libdxl_protocol1.so

$(BUS_GEN)/bus_variables.h: fmus/bus/make_model_description.py \
                            fmus/common/fmi2_model_description.py models/robot.toml \
                            models/params.py | $(STAMP)
	$(PYTHON) fmus/bus/make_model_description.py --robot models/robot.toml \
	    --xml $(BUS_GEN)/modelDescription.xml --header $@
$(BUS_GEN)/modelDescription.xml: $(BUS_GEN)/bus_variables.h

$(eval $(call c_fmu,DynamixelBus,$(BUS_GEN),$(BUS_SOURCES),-Ifmus/bus))
$(eval $(call c_fmu3,DynamixelBus,$(BUS_GEN),$(BUS_SOURCES),-Ifmus/bus))
$(FMU_BUILD)/DynamixelBus/binaries/linux64/DynamixelBus.so: $(BUS_HEADERS) \
    $(BUS_GEN)/bus_variables.h fmus/bus/build.mk

$(DXL_CODEC_LIB): fmus/bus/dxl_protocol1.c fmus/bus/dxl_protocol1.h
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_C99) -shared -o $@ fmus/bus/dxl_protocol1.c

BUILD_TARGETS += $(DXL_CODEC_LIB)
