# WiFi fingerprint maps and localisation (paper section IV-B and Mirowski et al., IPIN
# 2011). Pure functions on core types: no SQLite, HTTP or file I/O.
rfs_add_module(fingerprint
  SOURCES
    device_calibration.cc
    evaluation.cc
    fingerprint_map.cc
    histogram.cc
    localizer.cc
    localizer_baselines.cc
    localizer_estimate.cc
    localizer_kl.cc
    localizer_levels.cc
    localizer_offset.cc
    localizer_options.cc
    localizer_query.cc
    map_builder.cc
    map_change.cc
    map_options.cc
    tracker.cc
  PUBLIC_DEPS rfs::core)

# Test and benchmark helpers: the real datasets read through the ingest importers, and simulated
# surveys (the one place fingerprint/ code touches ingest/ and sim/; the library never links them).
add_library(rfs_fingerprint_testing STATIC testing/datasets.cc testing/sim_survey.cc
            testing/synthetic.cc)
target_link_libraries(rfs_fingerprint_testing PUBLIC rfs::fingerprint rfs::core rfs::sim
                      PRIVATE rfs::ingest rfs_warnings)

rfs_add_tests(fingerprint_test
  SOURCES
    campus_test.cc
    device_calibration_test.cc
    evaluation_test.cc
    histogram_test.cc
    localizer_options_test.cc
    localizer_test.cc
    map_builder_test.cc
    map_change_test.cc
    map_options_test.cc
    simulated_survey_test.cc
    tracker_test.cc
    uji_test.cc
  DEPS rfs::fingerprint rfs_fingerprint_testing)
