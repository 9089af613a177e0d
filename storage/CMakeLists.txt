rfs_add_module(storage
  SOURCES
    data_dir.cc
    database.cc
    fingerprint_store.cc
    frame_store.cc
    job_store.cc
    postgres_database.cc
    postgres_error.cc
    run_store.cc
    schema.cc
    sha256.cc
    sql_dialect.cc
    sqlite_database.cc
    stream_tables.cc
    survey_store.cc
    token_store.cc
    upload_store.cc
  PUBLIC_DEPS rfs::core
  PRIVATE_DEPS OpenSSL::Crypto PostgreSQL::PostgreSQL SQLite::SQLite3)

rfs_add_tests(storage_test
  SOURCES
    data_dir_test.cc
    database_test.cc
    fingerprint_store_test.cc
    frame_store_test.cc
    job_store_test.cc
    run_store_test.cc
    schema_test.cc
    sha256_test.cc
    stream_tables_test.cc
    survey_store_test.cc
    token_store_test.cc
    upload_store_test.cc
    testing/postgres_server.cc
  DEPS rfs::storage PostgreSQL::PostgreSQL SQLite::SQLite3)
