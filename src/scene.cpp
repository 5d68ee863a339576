#include "granflow/scene.hpp"

#include <toml.hpp>

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

namespace granflow {

struct Scene::Impl {
    std::string name;
    std::string text;
    std::vector<std::string> overrides;
    toml::value root;
    mutable std::set<std::string> used;
};

namespace {

std::vector<std::string> split_key(const std::string& key) {
    std::vector<std::string> parts;
    std::stringstream ss(key);
    std::string part;
    while (std::getline(ss, part, '.')) parts.push_back(part);
    return parts;
}

const toml::value* lookup(const toml::value& root, const std::string& key) {
    const toml::value* v = &root;
    for (const auto& part : split_key(key)) {
        if (!v->is_table()) return nullptr;
        const auto& t = v->as_table();
        auto it = t.find(part);
        if (it == t.end()) return nullptr;
        v = &it->second;
    }
    return v;
}

std::string location_of(const Scene::Impl& s, const toml::value& v) {
    const auto loc = v.location();
    if (loc.line() == 0 || loc.file_name() == "unknown file") return s.name;
    if (loc.file_name().rfind("--set", 0) == 0) return "--set";
    return s.name + ":" + std::to_string(loc.line());
}

std::string one_line(std::string s) {
    // toml11 explains parse errors over several lines; keep the first meaningful ones joined.
    std::replace(s.begin(), s.end(), '\n', ' ');
    std::string out;
    bool space = false;
    for (char c : s) {
        if (c == ' ') {
            if (!space) out += c;
            space = true;
        } else {
            out += c;
            space = false;
        }
    }
    return out;
}

std::string show(const toml::value& v) {
    std::ostringstream os;
    if (v.is_table()) return "(table)";
    os << v;
    std::string s = one_line(os.str()); // arrays print over several lines
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    return s;
}

void apply_override(toml::value& root, const std::string& assignment) {
    const auto eq = assignment.find('=');
    if (eq == std::string::npos || eq == 0)
        throw InputError("--set " + assignment + ": expected section.key=value");
    const std::string key = assignment.substr(0, eq);
    const std::string value_text = assignment.substr(eq + 1);
    toml::value parsed;
    try {
        std::istringstream is("x = " + value_text);
        parsed = toml::parse(is, "--set " + key).at("x");
    } catch (const std::exception&) {
        std::istringstream is("x = \"" + value_text + "\"");
        try {
            parsed = toml::parse(is, "--set " + key).at("x");
        } catch (const std::exception&) {
            throw InputError("--set " + assignment + ": value is not valid TOML");
        }
    }
    auto parts = split_key(key);
    toml::value* v = &root;
    for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
        if (!v->is_table())
            throw InputError("--set " + assignment + ": " + parts[i] + " is not a table");
        auto& t = v->as_table();
        if (t.find(parts[i]) == t.end()) t[parts[i]] = toml::table{};
        v = &t[parts[i]];
    }
    if (!v->is_table()) throw InputError("--set " + assignment + ": parent of key is not a table");
    v->as_table()[parts.back()] = parsed;
}

void collect_leaves(const toml::value& v, const std::string& prefix,
                    std::vector<std::pair<std::string, const toml::value*>>& out) {
    if (v.is_table()) {
        for (const auto& [k, child] : v.as_table())
            collect_leaves(child, prefix.empty() ? k : prefix + "." + k, out);
        if (v.as_table().empty() && !prefix.empty()) out.emplace_back(prefix, &v);
    } else {
        out.emplace_back(prefix, &v);
    }
}

} // namespace

Scene Scene::from_string(const std::string& text, const std::string& name,
                         const std::vector<std::string>& overrides) {
    Scene s;
    s.impl_ = std::make_shared<Impl>();
    s.impl_->name = name;
    s.impl_->text = text;
    s.impl_->overrides = overrides;
    try {
        std::istringstream is(text);
        s.impl_->root = toml::parse(is, name);
    } catch (const toml::syntax_error& e) {
        throw InputError(one_line(e.what()));
    } catch (const std::exception& e) {
        throw InputError(name + ": " + one_line(e.what()));
    }
    for (const auto& o : overrides) apply_override(s.impl_->root, o);
    return s;
}

Scene Scene::from_file(const std::string& path, const std::vector<std::string>& overrides) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path + ": cannot read scene file");
    std::stringstream buffer;
    buffer << in.rdbuf();
    return from_string(buffer.str(), path, overrides);
}

bool Scene::has(const std::string& key) const {
    return lookup(impl_->root, key) != nullptr;
}

namespace {
template <class F>
auto typed(const Scene& scene, const Scene::Impl& impl, const std::string& key, const char* type,
           F convert) {
    const toml::value* v = lookup(impl.root, key);
    if (!v) scene.fail(key, "missing required key");
    impl.used.insert(key);
    try {
        return convert(*v);
    } catch (const std::exception&) {
        scene.fail(key, std::string("expected ") + type);
    }
}
} // namespace

double Scene::get_double(const std::string& key) const {
    return typed(*this, *impl_, key, "a number", [](const toml::value& v) -> double {
        if (v.is_integer()) return static_cast<double>(v.as_integer());
        return v.as_floating();
    });
}

double Scene::get_double(const std::string& key, double fallback) const {
    return has(key) ? get_double(key) : fallback;
}

std::int64_t Scene::get_int(const std::string& key) const {
    return typed(*this, *impl_, key, "an integer",
                 [](const toml::value& v) -> std::int64_t { return v.as_integer(); });
}

std::int64_t Scene::get_int(const std::string& key, std::int64_t fallback) const {
    return has(key) ? get_int(key) : fallback;
}

bool Scene::get_bool(const std::string& key, bool fallback) const {
    if (!has(key)) return fallback;
    return typed(*this, *impl_, key, "true or false",
                 [](const toml::value& v) -> bool { return v.as_boolean(); });
}

std::string Scene::get_string(const std::string& key) const {
    return typed(*this, *impl_, key, "a string",
                 [](const toml::value& v) -> std::string { return v.as_string().str; });
}

std::string Scene::get_string(const std::string& key, const std::string& fallback) const {
    return has(key) ? get_string(key) : fallback;
}

std::vector<double> Scene::get_doubles(const std::string& key,
                                       const std::vector<double>& fallback) const {
    if (!has(key)) return fallback;
    return typed(*this, *impl_, key, "an array of numbers",
                 [](const toml::value& v) -> std::vector<double> {
                     std::vector<double> out;
                     for (const auto& x : v.as_array())
                         out.push_back(x.is_integer() ? static_cast<double>(x.as_integer())
                                                      : x.as_floating());
                     return out;
                 });
}

std::vector<double> Scene::get_numbers(const std::string& key,
                                       const std::vector<double>& fallback) const {
    if (!has(key)) return fallback;
    return typed(*this, *impl_, key, "a number or an array of numbers",
                 [](const toml::value& v) -> std::vector<double> {
                     auto number = [](const toml::value& x) {
                         return x.is_integer() ? static_cast<double>(x.as_integer())
                                               : x.as_floating();
                     };
                     if (!v.is_array()) return {number(v)};
                     std::vector<double> out;
                     for (const auto& x : v.as_array()) out.push_back(number(x));
                     return out;
                 });
}

std::string Scene::require_one_of(const std::string& a, const std::string& b) const {
    const bool ha = has(a), hb = has(b);
    if (ha && hb) fail(b, "give either " + a + " or " + b + ", not both");
    if (!ha && !hb)
        throw InputError(impl_->name + ": missing required key " + a + " (or " + b + ")");
    return ha ? a : b;
}

void Scene::fail(const std::string& key, const std::string& message) const {
    const toml::value* v = lookup(impl_->root, key);
    if (!v) throw InputError(impl_->name + ": " + key + ": " + message);
    throw InputError(location_of(*impl_, *v) + ": " + key + " = " + show(*v) + ": " + message);
}

void Scene::finish() const {
    std::vector<std::pair<std::string, const toml::value*>> leaves;
    collect_leaves(impl_->root, "", leaves);
    std::vector<std::pair<std::size_t, std::string>> unused;
    for (const auto& [key, v] : leaves)
        if (!impl_->used.count(key)) unused.emplace_back(v->location().line(), key);
    if (unused.empty()) return;
    std::sort(unused.begin(), unused.end());
    fail(unused.front().second, "unknown key (misspelt, or not used by this kind of run)");
}

const std::string& Scene::name() const {
    return impl_->name;
}
const std::string& Scene::text() const {
    return impl_->text;
}
const std::vector<std::string>& Scene::overrides() const {
    return impl_->overrides;
}

std::string Scene::effective_text() const {
    std::ostringstream os;
    os << impl_->root;
    return os.str();
}

} // namespace granflow
