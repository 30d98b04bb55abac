# Rss6Plant.fmu: pythonfmu slave around models/plant.py. The FMU runs the host's installed
# rss6 packages (models, controller), so it is rebuilt only when its interface changes.
PLANT_FMU := $(FMU_BUILD)/Rss6Plant.fmu

$(PLANT_FMU): fmus/plant/rss6_plant_fmu.py fmus/plant/build_fmu.py fmus/plant/build.mk \
		models/robot.toml $(CONTROLLER_LIB) $(STAMP)
	$(PYTHON) fmus/plant/build_fmu.py $@

BUILD_TARGETS += $(PLANT_FMU)
