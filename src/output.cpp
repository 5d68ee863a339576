#include "granflow/output.hpp"

#include "granflow/scene.hpp"

#include <nlohmann/json.hpp>

#include <cerrno>
#include <csignal>
#include <fcntl.h>
#include <fstream>
#include <functional>
#include <system_error>
#include <unistd.h>

namespace granflow {

PendingFile::PendingFile(std::filesystem::path final_path) : final_(std::move(final_path)) {
    temporary_ = final_;
    temporary_ += ".tmp." + std::to_string(::getpid());
}

PendingFile::~PendingFile() {
    if (!committed_) {
        std::error_code ec;
        std::filesystem::remove(temporary_, ec);
    }
}

namespace {
// Data and metadata on disk before a rename publishes them: a crash after the rename must
// never leave a name pointing at blocks that were still in the page cache.
void sync_path(const std::filesystem::path& p, bool directory) {
    const int fd = ::open(p.c_str(), directory ? O_RDONLY | O_DIRECTORY : O_RDONLY);
    if (fd < 0) return;
    ::fsync(fd);
    ::close(fd);
}
} // namespace

void PendingFile::commit() {
    sync_path(temporary_, false);
    std::error_code ec;
    std::filesystem::rename(temporary_, final_, ec);
    if (ec) throw InputError(final_.string() + ": cannot move output into place: " + ec.message());
    committed_ = true;
    sync_path(final_.has_parent_path() ? final_.parent_path() : ".", true);
}

void prepare_output_directory(const std::filesystem::path& dir) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec || !std::filesystem::is_directory(dir))
        throw InputError(dir.string() + ": cannot create output directory" +
                         (ec ? ": " + ec.message() : ""));
    if (::access(dir.c_str(), W_OK) != 0)
        throw InputError(dir.string() + ": output directory is not writable");
}

void write_text_file(const std::filesystem::path& path, const std::string& text) {
    PendingFile pending(path);
    {
        std::ofstream out(pending.temporary(), std::ios::binary);
        out << text;
        if (!out) throw InputError(path.string() + ": cannot write");
    }
    pending.commit();
}

bool complete_output(const std::filesystem::path& dir) {
    std::ifstream in(dir / "summary.json");
    if (!in) return false;
    const auto j = nlohmann::json::parse(in, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return false;
    // Recursively: a coupled summary holds those of its particles and its continuum.
    std::function<bool(const nlohmann::json&)> ok = [&](const nlohmann::json& o) {
        for (const auto& [key, value] : o.items()) {
            if (key == "error" && value.is_string() && !value.get<std::string>().empty())
                return false;
            if ((key == "status" || key == "stop_reason") &&
                (!value.is_string() || value.get<std::string>() != "tau_end reached"))
                return false;
            if (value.is_object() && !ok(value)) return false;
        }
        return true;
    };
    return ok(j);
}

namespace {
// name.tmp.<pid> (PendingFile's temporaries) of a process that no longer runs.
bool stale_temporary(const std::string& name) {
    const auto dot = name.rfind(".tmp.");
    if (dot == std::string::npos) return false;
    const std::string digits = name.substr(dot + 5);
    if (digits.empty() || digits.size() > 9 ||
        digits.find_first_not_of("0123456789") != std::string::npos)
        return false;
    const auto pid = static_cast<pid_t>(std::stol(digits));
    return pid != ::getpid() && ::kill(pid, 0) != 0 && errno == ESRCH;
}

void remove_stale_temporaries(const std::filesystem::path& dir, int depth) {
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec)) return;
    for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
        const std::string name = e.path().filename().string();
        if (stale_temporary(name))
            std::filesystem::remove_all(e.path(), ec);
        else if (depth > 0 && e.is_directory(ec))
            remove_stale_temporaries(e.path(), depth - 1);
    }
}
} // namespace

OutputGuard::OutputGuard(std::filesystem::path out) : out_(std::move(out)) {
    namespace fs = std::filesystem;
    std::error_code ec;
    previous_ = out_;
    previous_ += ".previous";
    // An earlier run was killed while its predecessor's outputs waited aside.
    if (fs::exists(previous_, ec)) {
        if (complete_output(out_)) {
            fs::remove_all(previous_, ec);
        } else {
            fs::remove_all(out_, ec);
            fs::rename(previous_, out_, ec);
            if (ec)
                throw InputError(previous_.string() +
                                 ": cannot restore the previous output: " + ec.message());
        }
    }
    remove_stale_temporaries(out_, 2);
    if (complete_output(out_)) {
        fs::rename(out_, previous_, ec);
        if (ec)
            throw InputError(out_.string() +
                             ": cannot keep the previous output aside: " + ec.message());
        kept_ = true;
    }
}

std::filesystem::path OutputGuard::finish(bool complete) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (!kept_) return {};
    kept_ = false;
    if (complete) {
        fs::remove_all(previous_, ec);
        return {};
    }
    fs::path partial = out_;
    partial += ".partial";
    fs::remove_all(partial, ec);
    fs::rename(out_, partial, ec);
    fs::rename(previous_, out_, ec);
    return partial;
}

} // namespace granflow
