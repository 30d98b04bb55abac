# Trivial.fmu: the adaptor-overhead baseline (one input copied to one output).
include fmus/common/fmu.mk
$(eval $(call c_fmu,Trivial,fmus/trivial,fmus/trivial/trivial.c))
$(eval $(call c_fmu3,Trivial,fmus/trivial,fmus/trivial/trivial.c))
