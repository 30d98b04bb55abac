# Rss6Plant.fmu: a C binary (plant_fmu.c on the shared adaptor, python_embed.c: finds, starts
# or joins CPython at run time, no link to libpython) around the Exudyn plant in Python.
# make_plant_fmu.py generates the model description, the binary's variable header and the
# resources (the slave, the project modules it imports, the robot file, python.cfg naming
# this build's Python) into $(PLANT_GEN).
include fmus/common/fmu.mk
PLANT_GEN := $(FMU_BUILD)/Rss6Plant.gen
PLANT_PYTHON_SOURCES := fmus/plant/rss6_plant_fmu.py fmus/plant/fmu_loader.py \
                        $(wildcard models/*.py models/*.toml)

$(PLANT_GEN)/plant_variables.h: fmus/plant/make_plant_fmu.py $(PLANT_PYTHON_SOURCES) \
        fmus/common/fmi2_model_description.py fmus/plant/build.mk | $(STAMP)
	$(PYTHON) fmus/plant/make_plant_fmu.py --out $(PLANT_GEN)
$(PLANT_GEN)/modelDescription.xml: $(PLANT_GEN)/plant_variables.h

$(eval $(call c_fmu,Rss6Plant,$(PLANT_GEN),fmus/plant/plant_fmu.c fmus/plant/python_embed.c,-Ifmus/plant -ldl -lpthread,$(PLANT_GEN)/resources))
$(FMU_BUILD)/Rss6Plant/binaries/linux64/Rss6Plant.so: $(PLANT_GEN)/plant_variables.h \
        fmus/plant/python_embed.h
$(FMU_BUILD)/Rss6Plant.fmu: $(PLANT_GEN)/plant_variables.h
