// The `simffd` command line (CLI11): run | scene. Returns the process exit code and never
// throws: 0 success, 1 error (message on stderr), 2 usage error, 3 verification failed.
#pragma once

namespace simffd::app {

int run_cli(int argc, char** argv);

}  // namespace simffd::app
