# fmus/common/fmu.mk: the rule every C FMU uses. Include it from your build.mk (guarded, so
# including it twice is harmless) and instantiate one FMU with
#
#   include fmus/common/fmu.mk
#   $(eval $(call c_fmu,Name,fmus/name,SOURCES,EXTRA_FLAGS,RESOURCES_DIR,EXTRA_BINARIES))
#
# Name: the modelIdentifier (gives fmus/build/Name.fmu and its Name.so); fmus/name: the
# folder with modelDescription.xml and the model's headers; SOURCES: the model's .c files
# (the adaptor fmus/common/fmi2_cosim.c is added); EXTRA_FLAGS: extra -I/-D/-l flags
# (optional); RESOURCES_DIR: a folder zipped as resources/ (optional); EXTRA_BINARIES:
# libraries the FMU carries beside its .so in binaries/linux64/ (optional; the .so finds
# them through -Wl,-rpath,'$ORIGIN' in EXTRA_FLAGS).
# -fvisibility=hidden: the binary exports only the fmi2* functions (their declarations in
# fmi2Functions.h carry FMI2_Export = visibility default), so a host that loads several FMUs
# RTLD_GLOBAL never binds one FMU's call to another's FMU_MODEL, fmu_log or rss6_* symbol.
ifndef FMU_COMMON_MK_INCLUDED
FMU_COMMON_MK_INCLUDED := 1
FMU_COMMON_DIR := fmus/common
FMU_COMMON_DEPS := fmus/common/fmi2_cosim.c fmus/common/fmu.mk $(wildcard fmus/common/fmi2*.h) \
                   fmus/common/fmu_model.h
FMU_PACKAGER := fmus/common/make_fmu.py

define c_fmu
$(FMU_BUILD)/$(1)/binaries/linux64/$(1).so: $(3) $(FMU_COMMON_DEPS) $(wildcard $(2)/*.h)
	@mkdir -p $$(@D)
	$(CC) $(CFLAGS_C99) -shared -fvisibility=hidden -I$(FMU_COMMON_DIR) -I$(2) $(4) \
	    -o $$@ $(3) $(FMU_COMMON_DIR)/fmi2_cosim.c -lm

$(FMU_BUILD)/$(1).fmu: $(2)/modelDescription.xml $(FMU_BUILD)/$(1)/binaries/linux64/$(1).so \
                       $(FMU_PACKAGER) $(if $(5),$(wildcard $(5)/*)) $(6) | $(STAMP)
	$(PYTHON) $(FMU_PACKAGER) --model-description $(2)/modelDescription.xml \
	    --binary $(FMU_BUILD)/$(1)/binaries/linux64/$(1).so \
	    $(if $(5),--resources $(5)) $(foreach b,$(6),--extra-binary $(b)) --out $$@

BUILD_TARGETS += $(FMU_BUILD)/$(1).fmu
endef

# c_fmu3: the same model also as an FMI 3.0 co-simulation FMU, fmus/build/fmi3/Name.fmu
# (same arguments as c_fmu; call it after c_fmu): the FMI 3.0 adaptor
# fmi3_cosim.c on the FMI 2.0 one, only fmi3* exported (fmi3.map), the description
# converted from the FMI 2.0 one (fmi3_model_description.py). The FMI 2.0 binary is a
# prerequisite, so whatever it needs first (generated headers) exists.
FMI3_COMMON_DEPS := fmus/common/fmi3_cosim.c fmus/common/fmi3.map $(FMU_COMMON_DEPS)
FMI3_DESCRIPTION := fmus/common/fmi3_model_description.py

define c_fmu3
$(FMU_BUILD)/fmi3/$(1)/binaries/x86_64-linux/$(1).so: $(FMU_BUILD)/$(1)/binaries/linux64/$(1).so \
        $(FMI3_COMMON_DEPS)
	@mkdir -p $$(@D)
	$(CC) $(CFLAGS_C99) -shared -fvisibility=hidden -Wl,--version-script=$(FMU_COMMON_DIR)/fmi3.map \
	    -I$(FMU_COMMON_DIR) -I$(2) $(4) -o $$@ $(3) $(FMU_COMMON_DIR)/fmi2_cosim.c \
	    $(FMU_COMMON_DIR)/fmi3_cosim.c -lm

$(FMU_BUILD)/fmi3/$(1)/modelDescription.xml: $(2)/modelDescription.xml $(FMI3_DESCRIPTION) | $(STAMP)
	@mkdir -p $$(@D)
	$(PYTHON) $(FMI3_DESCRIPTION) $(2)/modelDescription.xml $$@

$(FMU_BUILD)/fmi3/$(1).fmu: $(FMU_BUILD)/fmi3/$(1)/modelDescription.xml \
        $(FMU_BUILD)/fmi3/$(1)/binaries/x86_64-linux/$(1).so $(FMU_PACKAGER) \
        $(if $(5),$(wildcard $(5)/*)) $(6) | $(STAMP)
	$(PYTHON) $(FMU_PACKAGER) --model-description $(FMU_BUILD)/fmi3/$(1)/modelDescription.xml \
	    --binary $(FMU_BUILD)/fmi3/$(1)/binaries/x86_64-linux/$(1).so --platform x86_64-linux \
	    $(if $(5),--resources $(5)) $(foreach b,$(6),--extra-binary $(b)) --out $$@

BUILD_TARGETS += $(FMU_BUILD)/fmi3/$(1).fmu
endef
endif
