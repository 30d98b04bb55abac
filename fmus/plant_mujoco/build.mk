# Rss6PlantMuJoCo.fmu: the plant on MuJoCo's C API (fmus/plant_mujoco/plant_mujoco.c) with the
# shared MX-64T servo model (models/mx64_servo.c). modelDescription.xml, the C header and the
# MJCF (resources/) are generated from models/robot.toml; MuJoCo's headers and libmujoco come
# from the mujoco wheel in the venv, and the FMU carries libmujoco beside its .so ($ORIGIN).
include fmus/common/fmu.mk
PM_GENERATED := $(FMU_BUILD)/Rss6PlantMuJoCo_generated
PM_BINARIES := $(FMU_BUILD)/Rss6PlantMuJoCo/binaries/linux64
PM_MUJOCO_LIB := $(PM_BINARIES)/libmujoco.so.4.0.0
PM_SOURCES := fmus/plant_mujoco/plant_mujoco.c models/mx64_servo.c
MX64_SERVO_LIB := $(BUILD)/lib/libmx64_servo.so
PM_COMMA := ,

$(PM_GENERATED)/modelDescription.xml $(PM_GENERATED)/plant_mujoco_generated.h &: \
        fmus/plant_mujoco/generate.py fmus/common/fmi2_model_description.py models/robot.toml \
        models/params.py models/plant.py models/plant_variables.py fmus/plant/rss6_plant_fmu.py | $(STAMP)
	$(PYTHON) fmus/plant_mujoco/generate.py --out $(PM_GENERATED)

# MuJoCo's headers and library, copied from the installed wheel (pyproject.toml pins it)
$(PM_MUJOCO_LIB): $(STAMP)
	@mkdir -p $(@D) $(PM_GENERATED)/include
	mujoco_dir=$$($(PYTHON) -c 'import mujoco, os; print(os.path.dirname(mujoco.__file__))') && \
	    rm -rf $(PM_GENERATED)/include/mujoco && \
	    cp -r $$mujoco_dir/include/mujoco $(PM_GENERATED)/include/ && \
	    cp $$mujoco_dir/$(@F) $@

$(FMU_BUILD)/Rss6PlantMuJoCo/binaries/linux64/Rss6PlantMuJoCo.so: models/mx64_servo.h \
    $(PM_GENERATED)/plant_mujoco_generated.h fmus/plant_mujoco/build.mk

$(eval $(call c_fmu,Rss6PlantMuJoCo,$(PM_GENERATED),$(PM_SOURCES) $(PM_MUJOCO_LIB),-I$(PM_GENERATED)/include -Imodels -Wl$(PM_COMMA)-rpath$(PM_COMMA)'$$$$ORIGIN',$(PM_GENERATED)/resources,$(PM_MUJOCO_LIB)))
$(eval $(call c_fmu3,Rss6PlantMuJoCo,$(PM_GENERATED),$(PM_SOURCES) $(PM_MUJOCO_LIB),-I$(PM_GENERATED)/include -Imodels -Wl$(PM_COMMA)-rpath$(PM_COMMA)'$$$$ORIGIN',$(PM_GENERATED)/resources,$(PM_MUJOCO_LIB)))

# the servo model alone, for the tests that compare it with models/mx64.py (ctypes)
$(MX64_SERVO_LIB): models/mx64_servo.c models/mx64_servo.h
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_C99) -shared -o $@ models/mx64_servo.c -lm

BUILD_TARGETS += $(MX64_SERVO_LIB)
