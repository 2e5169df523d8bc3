motionprior_add_test(model_test SOURCES model_test.cc LIBS motionprior_model)
