#include "cli/app.h"

// The image pipelines (visual rotation, RGB-D odometry) want glibc to keep
// freed memory mapped (mallopt M_MMAP_THRESHOLD / M_TRIM_THRESHOLD, see
// docs/algorithms.md); that is set where they run, not here, because it makes
// every other command, the ingest among them, hold more memory.
int main(int argc, char** argv) { return rfs::cli::RunCli(argc, argv); }
