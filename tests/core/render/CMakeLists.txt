motionprior_add_test(render_test SOURCES render_test.cc LIBS motionprior_render)
motionprior_add_test(gif_test SOURCES gif_test.cc LIBS motionprior_render)
