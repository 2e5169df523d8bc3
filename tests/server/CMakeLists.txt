# The service end to end: a real server on an ephemeral loopback port, the
# client library, a tiny trained checkpoint (tiny_prior.cc).
motionprior_add_test(service_e2e_test
  SOURCES service_e2e_test.cc tiny_prior.cc
  LIBS motionprior_server_lib motionprior_client)

# A test checkpoint of any architecture, for bench/service_load and manual checks.
add_executable(make_test_prior make_test_prior.cc tiny_prior.cc)
motionprior_target_defaults(make_test_prior)
target_link_libraries(make_test_prior PRIVATE motionprior_model motionprior_test_support CLI11::CLI11)
