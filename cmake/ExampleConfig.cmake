# Run at build time (cmake -P): BIN config example, for the service's data directory, into OUT.
execute_process(COMMAND "${BIN}" config example --data /var/lib/rfsurvey
                OUTPUT_FILE "${OUT}.tmp" RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "rfsurvey config example failed (${rc})")
endif()
file(RENAME "${OUT}.tmp" "${OUT}")
