motionprior_add_test(geometry_test SOURCES rotations_test.cc kinematics_test.cc LIBS motionprior_geometry)
# Point clouds for completion (issue 7): surface sampling and Chamfer distance.
motionprior_add_test(point_cloud_test SOURCES surface_sampling_test.cc nearest_neighbors_test.cc chamfer_test.cc
                     farthest_point_sampling_test.cc
                     LIBS motionprior_geometry)
