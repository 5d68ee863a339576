#include "child_run.hpp"

#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <stdexcept>

extern char** environ;

namespace granflow {

namespace {
std::string self_executable() {
    char buf[4096];
    const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
    if (n <= 0) throw std::runtime_error("cannot find the granflow executable (/proc/self/exe)");
    buf[n] = 0;
    return buf;
}
} // namespace

pid_t start_run(const std::string& scene, const std::filesystem::path& out,
                const std::vector<std::string>& sets) {
    static const std::string exe = self_executable();
    std::vector<std::string> args = {exe, "run", scene, "--out", out.string(), "--quiet"};
    for (const auto& s : sets) {
        args.push_back("--set");
        args.push_back(s);
    }
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    pid_t pid = 0;
    if (posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv.data(), environ) != 0)
        throw std::runtime_error("could not start " + exe + " run " + scene + " --out " +
                                 out.string());
    return pid;
}

ChildExit wait_child(pid_t pid) {
    int status = 0;
    rusage ru{};
    ChildExit e;
    e.pid = wait4(pid, &status, 0, &ru);
    if (e.pid < 0) return e;
    e.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    e.peak_mb = static_cast<double>(ru.ru_maxrss) / 1024.0;
    return e;
}

} // namespace granflow
