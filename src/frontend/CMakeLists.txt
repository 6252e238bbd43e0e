mvio_add_module(frontend SOURCES feature_tracker.cc corner_detector.cc patch_aligner.cc outlier_rejection.cc
                DEPS mvio::vision PRIVATE_DEPS mvio::opencv)
