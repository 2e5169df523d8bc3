# Checks of the deployment files (deploy/k8s; docs/deploy.md). Debian's own
# Python, which has python3-yaml (deploy/setup.sh); the `python3` on PATH may
# be another interpreter without it.
add_test(NAME k8s_manifests_test
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/k8s/validate.py
                 --server $<TARGET_FILE:motionprior-server>)
# The checker itself: broken copies of the manifests must each be caught.
add_test(NAME k8s_validator_self_test
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/k8s/validate.py --self-test)
set_tests_properties(k8s_manifests_test k8s_validator_self_test PROPERTIES LABELS deploy)
