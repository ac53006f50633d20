#include "robustness_util.hpp"

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include <fcntl.h>
#include <grp.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace simffd::robustness {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

// execve's argv and envp (this environment with options.env applied), built before fork:
// the child must not allocate.
struct ExecArgs {
    std::vector<std::string> env_strings, arg_strings;
    std::vector<char*> envp, argv;
    ExecArgs(const std::vector<std::string>& args, const ProcessOptions& options) : arg_strings(args) {
        for (char** e = environ; *e; ++e) {
            std::string kv = *e;
            if (!options.env.count(kv.substr(0, kv.find('=')))) env_strings.push_back(kv);
        }
        for (auto& [key, value] : options.env)
            if (value) env_strings.push_back(key + "=" + *value);
        for (auto& s : env_strings) envp.push_back(s.data());
        envp.push_back(nullptr);
        for (auto& a : arg_strings) argv.push_back(a.data());
        argv.push_back(nullptr);
    }
};

}  // namespace

ProcessResult run_process(const std::vector<std::string>& args, const ProcessOptions& options) {
    ProcessResult r;
    int out_pipe[2], err_pipe[2];
    if (::pipe(out_pipe) != 0) return r;
    if (::pipe(err_pipe) != 0) {
        ::close(out_pipe[0]);
        ::close(out_pipe[1]);
        return r;
    }
    // Everything the child needs is prepared before fork (no allocation after it).
    ExecArgs exec(args, options);
    std::vector<char*>& envp = exec.envp;
    std::vector<char*>& argv = exec.argv;

    const auto start = Clock::now();
    const pid_t pid = ::fork();
    if (pid < 0) return r;
    if (pid == 0) {
        ::setpgid(0, 0);  // its own group: a timeout kills the importer child too
        ::dup2(out_pipe[1], STDOUT_FILENO);
        ::dup2(err_pipe[1], STDERR_FILENO);
        ::close(out_pipe[0]);
        ::close(err_pipe[0]);
        ::close(out_pipe[1]);
        ::close(err_pipe[1]);
        const int null_in = ::open("/dev/null", O_RDONLY);
        if (null_in >= 0) ::dup2(null_in, STDIN_FILENO);
        if (options.file_size_limit >= 0) {
            ::signal(SIGXFSZ, SIG_IGN);  // a write past the limit fails with EFBIG instead
            rlimit limit{rlim_t(options.file_size_limit), rlim_t(options.file_size_limit)};
            ::setrlimit(RLIMIT_FSIZE, &limit);
        }
        if (options.drop_privileges && ::geteuid() == 0) {
            if (::setgroups(0, nullptr) != 0 || ::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(126);
        }
        ::execve(argv[0], argv.data(), envp.data());
        ::_exit(127);
    }
    ::setpgid(pid, pid);
    ::close(out_pipe[1]);
    ::close(err_pipe[1]);
    r.started = true;

    const auto deadline = start + std::chrono::milliseconds(long(options.timeout_seconds * 1000));
    pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
    std::string* sinks[2] = {&r.out, &r.err};
    bool open[2] = {true, true};
    bool exited = false;
    int status = 0;
    Clock::time_point exited_at;
    char buffer[1 << 14];
    for (;;) {
        if (!exited && ::waitpid(pid, &status, WNOHANG) == pid) {
            exited = true;
            exited_at = Clock::now();
        }
        if (!open[0] && !open[1] && exited) break;
        const auto now = Clock::now();
        // After the process exits, give the pipes a moment to drain; a member of its group
        // holding them longer is a leftover process: it is killed below.
        if (exited && now - exited_at > std::chrono::seconds(2)) break;
        if (!exited && now > deadline) {
            r.timed_out = true;
            ::kill(-pid, SIGKILL);
            ::waitpid(pid, &status, 0);
            exited = true;
            break;
        }
        for (int i = 0; i < 2; ++i) fds[i].fd = open[i] ? (i ? err_pipe[0] : out_pipe[0]) : -1;
        const int ready = ::poll(fds, 2, 50);
        if (ready <= 0) continue;
        for (int i = 0; i < 2; ++i) {
            if (!open[i] || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
            const ssize_t n = ::read(fds[i].fd, buffer, sizeof buffer);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0)
                open[i] = false;
            else
                sinks[i]->append(buffer, std::size_t(n));
        }
    }
    ::kill(-pid, SIGKILL);  // nothing of the group may outlive the test
    ::close(out_pipe[0]);
    ::close(err_pipe[0]);
    r.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
    if (WIFSIGNALED(status) && !r.timed_out) r.signal = WTERMSIG(status);
    return r;
}

int start_process(const std::vector<std::string>& args, const ProcessOptions& options) {
    ExecArgs exec(args, options);
    std::vector<char*>& envp = exec.envp;
    std::vector<char*>& argv = exec.argv;
    const pid_t pid = ::fork();
    if (pid < 0) return -1;
    if (pid == 0) {
        ::setpgid(0, 0);
        const int null_fd = ::open("/dev/null", O_RDWR);
        if (null_fd >= 0) {
            ::dup2(null_fd, STDIN_FILENO);
            ::dup2(null_fd, STDOUT_FILENO);
            ::dup2(null_fd, STDERR_FILENO);
        }
        ::execve(argv[0], argv.data(), envp.data());
        ::_exit(127);
    }
    ::setpgid(pid, pid);
    return pid;
}

namespace {
// State and parent pid from /proc/PID/stat ("pid (comm) S ppid ..."; comm may hold spaces).
bool read_stat(int pid, char& state, int& ppid) {
    const std::string stat = read_bytes("/proc/" + std::to_string(pid) + "/stat");
    const std::size_t close = stat.rfind(')');
    if (close == std::string::npos) return false;
    std::istringstream rest(stat.substr(close + 1));
    return bool(rest >> state >> ppid);
}
}  // namespace

std::vector<int> children_of(int pid) {
    std::vector<int> found;
    std::error_code ec;
    for (auto it = fs::directory_iterator("/proc", ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
        const std::string name = it->path().filename().string();
        if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
        char state = 0;
        int ppid = 0;
        if (read_stat(std::stoi(name), state, ppid) && ppid == pid && state != 'Z' && state != 'X')
            found.push_back(std::stoi(name));
    }
    return found;
}

bool is_alive(int pid) {
    char state = 0;
    int ppid = 0;
    return read_stat(pid, state, ppid) && state != 'Z' && state != 'X';
}

std::string process_limit(int pid, const std::string& name) {
    std::istringstream lines(read_bytes("/proc/" + std::to_string(pid) + "/limits"));
    for (std::string line; std::getline(lines, line);)
        if (line.rfind(name, 0) == 0) {
            std::istringstream words(line.substr(name.size()));
            std::string soft, hard;
            words >> soft >> hard;
            return soft + " " + hard;
        }
    return "";
}

ProcessResult simffd(std::vector<std::string> args, ProcessOptions options) {
    args.insert(args.begin(), SIMFFD_CLI_PATH);
    if (!options.env.count("SIMFFD_IMPORT_TIMEOUT")) options.env["SIMFFD_IMPORT_TIMEOUT"] = "10";
    return run_process(args, options);
}

std::string describe(const ProcessResult& r) {
    std::ostringstream s;
    s << "started " << r.started << ", timed out " << r.timed_out << ", exit code " << r.exit_code
      << ", signal " << r.signal << ", " << r.seconds << " s\n--- stderr ---\n"
      << r.err.substr(0, 4000) << "\n--- stdout ---\n"
      << r.out.substr(0, 1000);
    return s.str();
}

::testing::AssertionResult contains(const std::string& text, const std::string& part) {
    if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << "expected \"" << part << "\" in:\n" << text;
}

std::string read_bytes(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void write_bytes(const fs::path& path, const std::string& bytes) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), std::streamsize(bytes.size()));
}

std::map<std::string, std::string> snapshot(const fs::path& dir) {
    std::map<std::string, std::string> files;
    std::error_code ec;
    for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
         it.increment(ec))
        if (it->is_regular_file()) files[fs::relative(it->path(), dir).string()] = read_bytes(it->path());
    return files;
}

std::vector<std::string> temp_files(const fs::path& dir) {
    std::vector<std::string> found;
    std::error_code ec;
    for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
         it.increment(ec))
        if (it->path().filename().string().find(".tmp") != std::string::npos) found.push_back(it->path().string());
    return found;
}

}  // namespace simffd::robustness
