motionprior_add_test(train_test SOURCES trainer_test.cc diagnostics_test.cc sequence_prior_trainer_test.cc
                     LIBS motionprior_train motionprior_test_body)
motionprior_add_test(realism_test SOURCES realism_test.cc LIBS motionprior_train motionprior_test_body)
