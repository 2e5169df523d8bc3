add_test(NAME training_only_configure_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/training_only_configure_test.sh ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/training_only)
