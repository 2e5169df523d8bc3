motionprior_add_test(io_test SOURCES npz_test.cc LIBS motionprior_io)
