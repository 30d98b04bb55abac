# CascadeController.fmu: the controller core's cascade on the shared FMI adaptor.
# modelDescription.xml and the glue's header are generated from models/robot.toml and the
# core's settings table (fmus/controller/generate.py), so start values are never retyped.
include fmus/common/fmu.mk
CASCADE_FMU_GENERATED := $(FMU_BUILD)/CascadeController_generated
CASCADE_FMU_SOURCES := fmus/controller/cascade_fmu.c $(CONTROLLER_CORE_SRC)

$(CASCADE_FMU_GENERATED)/modelDescription.xml $(CASCADE_FMU_GENERATED)/cascade_fmu_generated.h &: \
        fmus/controller/generate.py fmus/common/fmi2_model_description.py models/robot.toml \
        models/params.py controller/cascade.py \
        $(CONTROLLER_LIB) | $(STAMP)
	$(PYTHON) fmus/controller/generate.py --out $(CASCADE_FMU_GENERATED)

$(FMU_BUILD)/CascadeController/binaries/linux64/CascadeController.so: \
        $(CASCADE_FMU_GENERATED)/cascade_fmu_generated.h $(CONTROLLER_HEADERS)

$(eval $(call c_fmu,CascadeController,$(CASCADE_FMU_GENERATED),$(CASCADE_FMU_SOURCES),-I$(CONTROLLER_INCLUDE) $(CONTROLLER_OPTIMISATION)))
$(eval $(call c_fmu3,CascadeController,$(CASCADE_FMU_GENERATED),$(CASCADE_FMU_SOURCES),-I$(CONTROLLER_INCLUDE) $(CONTROLLER_OPTIMISATION)))
