// Helpers of the robustness suite (issue 6): running the CLI as a child process with a
// deadline (exit code, signal, stdout/stderr, wall time), the error message of a call, and
// small file utilities.
#pragma once

#include <cstddef>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace simffd::robustness {

struct ProcessResult {
    bool started = false;
    bool timed_out = false;   // killed at the deadline
    int exit_code = -1;       // when it exited
    int signal = 0;           // when a signal ended it
    double seconds = 0;
    std::string out, err;
    bool exited_with(int code) const { return started && !timed_out && signal == 0 && exit_code == code; }
};

// What the child gets besides arguments.
struct ProcessOptions {
    std::map<std::string, std::optional<std::string>> env;  // set (value) or unset (nullopt)
    double timeout_seconds = 60.0;
    long long file_size_limit = -1;  // RLIMIT_FSIZE in bytes (SIGXFSZ ignored); -1: none
    bool drop_privileges = false;    // as root: run as nobody (65534)
};

// Runs `args` (args[0] is the executable) and waits at most timeout_seconds (then kills it).
ProcessResult run_process(const std::vector<std::string>& args, const ProcessOptions& options = {});

// Starts `args` without waiting: stdin/stdout/stderr on /dev/null, its own process group,
// the environment as run_process builds it. Returns the pid, or -1.
int start_process(const std::vector<std::string>& args, const ProcessOptions& options = {});

// Pids of the live (not zombie) processes whose parent is `pid`, from /proc.
std::vector<int> children_of(int pid);
// Whether `pid` is a live process (exists and is not a zombie).
bool is_alive(int pid);
// A line of /proc/PID/limits, e.g. "Max cpu time", as "soft hard" ("" when unreadable).
std::string process_limit(int pid, const std::string& name);

// The built CLI with these arguments; the import deadline is short (SIMFFD_IMPORT_TIMEOUT)
// unless the options set it.
ProcessResult simffd(std::vector<std::string> args, ProcessOptions options = {});

// For messages in assertions.
std::string describe(const ProcessResult& r);

// The error message a call throws (any std::exception), or "(no error)".
template <class F>
std::string message_of(F&& f) {
    try {
        f();
    } catch (const std::exception& e) {
        return e.what();
    }
    return "(no error)";
}

// Asserts that `text` contains `part`, printing both.
::testing::AssertionResult contains(const std::string& text, const std::string& part);

std::string read_bytes(const std::filesystem::path& path);
void write_bytes(const std::filesystem::path& path, const std::string& bytes);
// Every file under `dir` (recursively), relative path → contents.
std::map<std::string, std::string> snapshot(const std::filesystem::path& dir);
// Paths under `dir` whose name looks like a temporary file (".tmp").
std::vector<std::string> temp_files(const std::filesystem::path& dir);

}  // namespace simffd::robustness
