#include "granflow/scene.hpp"

// toml++ compiled into this file (header-only mode), so that sanitizer and fuzzing builds
// instrument the parser too. It bounds the nesting depth and reports every error's position.
#define TOML_HEADER_ONLY 1
#define TOML_EXCEPTIONS 1
#include <toml++/toml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace granflow {

struct Scene::Impl {
    std::string name;
    std::string text;
    std::vector<std::string> overrides;
    toml::table root;
    mutable std::set<std::string> used;
};

namespace {

// Scene files are small; a larger one is not a scene (and would only cost time to parse).
constexpr std::size_t kMaxSceneBytes = 1 << 20;

std::vector<std::string> split_key(const std::string& key) {
    std::vector<std::string> parts;
    std::stringstream ss(key);
    std::string part;
    while (std::getline(ss, part, '.')) parts.push_back(part);
    return parts;
}

const toml::node* lookup(const toml::table& root, const std::string& key) {
    const toml::node* v = &root;
    for (const auto& part : split_key(key)) {
        const auto* t = v->as_table();
        if (!t) return nullptr;
        v = t->get(part);
        if (!v) return nullptr;
    }
    return v;
}

std::string location_of(const Scene::Impl& s, const toml::node& v) {
    const auto& src = v.source();
    const std::string file = src.path ? std::string(*src.path) : std::string();
    if (file.rfind("--set", 0) == 0) return "--set";
    if (src.begin.line == 0) return s.name;
    return s.name + ":" + std::to_string(src.begin.line);
}

// Printable and on one line: control characters and bytes that are not printable ASCII are
// shown as \xHH (a binary file given as a scene must not be echoed raw).
std::string printable(const std::string& s) {
    std::string out;
    for (unsigned char c : s) {
        if (c == '\n' || c == '\r' || c == '\t') {
            if (out.empty() || out.back() != ' ') out += ' ';
        } else if (c < 0x20 || c >= 0x7f) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\x%02X", c);
            out += buf;
        } else {
            out += static_cast<char>(c);
        }
    }
    if (out.size() > 200) out = out.substr(0, 200) + "...";
    return out;
}

// A value as the scene would write it: strings in double quotes, numbers in their shortest
// round-trip form, arrays element by element.
std::string show(const toml::node& v) {
    if (v.is_table()) return "(table)";
    if (const auto* a = v.as_array()) {
        std::string out = "[";
        for (std::size_t i = 0; i < a->size(); ++i) {
            if (i) out += ", ";
            out += show(*a->get(i));
            if (out.size() > 200) return out + ", ...]";
        }
        return out + "]";
    }
    if (const auto str = v.value_exact<std::string>()) return "\"" + printable(*str) + "\"";
    if (const auto d = v.value_exact<double>()) {
        char buf[40];
        for (int digits = 6; digits <= 17; ++digits) {
            std::snprintf(buf, sizeof buf, "%.*g", digits, *d);
            if (std::strtod(buf, nullptr) == *d || std::isnan(*d)) break;
        }
        std::string text = buf;
        if (text.find_first_of(".eni") == std::string::npos) text += ".0"; // a float stays one
        return text;
    }
    std::ostringstream os;
    v.visit([&os](const auto& x) { os << x; });
    return printable(os.str());
}

// toml++ 3.3 classifies some characters beyond ASCII as whitespace through a table whose
// gaps reach __builtin_unreachable (undefined behaviour, found by tests/fuzz): every code
// point c in [U+00A0, U+FEFF] whose bucket (c - 0xA0)/0x3FA is 0, 11 or 63 and that is not
// U+00A0, U+3000 or U+FEFF (so U+00A1-U+0499, the block around U+3000, U+FB26-U+FEFE; Latin-1
// accents, Greek and Cyrillic among them). Such characters in comments are replaced by '?'
// before parsing (comments carry nothing); anywhere else they are refused.
bool parser_unsafe(char32_t c) {
    if (c < 0xA0 || c > 0xFEFF || c == 0xA0 || c == 0x3000 || c == 0xFEFF) return false;
    const auto bucket = (static_cast<std::uint64_t>(c) - 0xA0) / 0x3FA;
    return bucket == 0 || bucket == 11 || bucket == 63;
}

std::string parser_safe_text(const std::string& text, const std::string& name) {
    std::string out = text;
    std::size_t line = 1;
    bool comment = false, in_basic = false, in_literal = false;
    for (std::size_t i = 0; i < out.size(); ++i) {
        const auto b = static_cast<unsigned char>(out[i]);
        if (b == '\n') {
            ++line;
            comment = false;
            continue;
        }
        if (b < 0x80) {
            // A rough view of where comments are: outside quotes, from # to the line's end.
            // Only what it calls a comment is rewritten, so its mistakes are harmless.
            if (!comment && !in_literal && b == '"' && (i == 0 || out[i - 1] != '\\'))
                in_basic = !in_basic;
            else if (!comment && !in_basic && b == '\'')
                in_literal = !in_literal;
            else if (!in_basic && !in_literal && b == '#')
                comment = true;
            continue;
        }
        // A UTF-8 sequence: its code point (invalid sequences are toml++'s to report).
        const int len = b >= 0xF0 ? 4 : b >= 0xE0 ? 3 : b >= 0xC0 ? 2 : 1;
        if (len == 1 || i + static_cast<std::size_t>(len) > out.size()) continue;
        char32_t c = b & (0x7F >> len);
        for (int k = 1; k < len; ++k)
            c = (c << 6) | (static_cast<unsigned char>(out[i + k]) & 0x3F);
        if (parser_unsafe(c)) {
            if (!comment) {
                char buf[16];
                std::snprintf(buf, sizeof buf, "U+%04X", static_cast<unsigned>(c));
                throw InputError(name + ":" + std::to_string(line) + ": character " + buf +
                                 " outside a comment: not accepted (the TOML parser, toml++ "
                                 "3.3, mishandles it)");
            }
            for (int k = 0; k < len; ++k) out[i + k] = '?';
        }
        i += static_cast<std::size_t>(len - 1);
    }
    return out;
}

toml::table parse_text(const std::string& text, const std::string& name) {
    if (text.size() > kMaxSceneBytes)
        throw InputError(name + ": " + std::to_string(text.size()) +
                         " bytes is not a scene (at most 1 MiB)");
    const std::string safe = parser_safe_text(text, name);
    try {
        return toml::parse(std::string_view(safe), std::string_view(name));
    } catch (const toml::parse_error& e) {
        const auto& b = e.source().begin;
        throw InputError(name + ":" + std::to_string(b.line) + ":" + std::to_string(b.column) +
                         ": " + printable(std::string(e.description())));
    }
}

void apply_override(toml::table& root, const std::string& assignment) {
    const auto eq = assignment.find('=');
    if (eq == std::string::npos || eq == 0)
        throw InputError("--set " + printable(assignment) + ": expected section.key=value");
    const std::string key = assignment.substr(0, eq);
    const std::string value_text = assignment.substr(eq + 1);
    toml::table parsed;
    try {
        parsed = toml::parse(parser_safe_text("x = " + value_text, "--set " + key), "--set " + key);
    } catch (const std::exception&) {
        try {
            parsed = toml::parse(parser_safe_text("x = \"" + value_text + "\"", "--set " + key),
                                 "--set " + key);
        } catch (const std::exception&) {
            throw InputError("--set " + printable(assignment) + ": value is not valid TOML");
        }
    }
    auto parts = split_key(key);
    if (parts.empty()) throw InputError("--set " + printable(assignment) + ": empty key");
    toml::table* t = &root;
    for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
        toml::node* child = t->get(parts[i]);
        if (!child) {
            t->insert(parts[i], toml::table{});
            child = t->get(parts[i]);
        }
        t = child->as_table();
        if (!t)
            throw InputError("--set " + printable(assignment) + ": " + parts[i] +
                             " is not a table");
    }
    t->insert_or_assign(parts.back(), std::move(*parsed.get("x")));
}

void collect_leaves(const toml::node& v, const std::string& prefix,
                    std::vector<std::pair<std::string, const toml::node*>>& out) {
    if (const auto* t = v.as_table()) {
        for (const auto& [k, child] : *t)
            collect_leaves(
                child, prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str()),
                out);
        if (t->empty() && !prefix.empty()) out.emplace_back(prefix, &v);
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
    s.impl_->root = parse_text(text, name);
    for (const auto& o : overrides) apply_override(s.impl_->root, o);
    return s;
}

Scene Scene::from_file(const std::string& path, const std::vector<std::string>& overrides) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec))
        throw InputError(path + ": is a directory, not a scene file");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path + ": cannot read scene file");
    std::stringstream buffer;
    buffer << in.rdbuf();
    return from_string(buffer.str(), path, overrides);
}

bool Scene::has(const std::string& key) const {
    return lookup(impl_->root, key) != nullptr;
}

bool Scene::is_string(const std::string& key) const {
    const toml::node* v = lookup(impl_->root, key);
    return v && v->is_string();
}

namespace {
// An integer or a float as a double.
double number(const toml::node& v) {
    if (const auto i = v.value_exact<std::int64_t>()) return static_cast<double>(*i);
    if (const auto d = v.value_exact<double>()) return *d;
    throw std::invalid_argument("not a number");
}
// An array of numbers (or, with scalar_too, a single number).
std::vector<double> numbers(const toml::node& v, bool scalar_too) {
    const auto* a = v.as_array();
    if (!a) {
        if (scalar_too) return {number(v)};
        throw std::invalid_argument("not an array");
    }
    std::vector<double> out;
    out.reserve(a->size());
    for (const auto& x : *a) out.push_back(number(x));
    return out;
}

template <class F>
auto typed(const Scene& scene, const Scene::Impl& impl, const std::string& key, const char* type,
           F convert) {
    const toml::node* v = lookup(impl.root, key);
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
    return typed(*this, *impl_, key, "a number", [](const toml::node& v) { return number(v); });
}

double Scene::get_double(const std::string& key, double fallback) const {
    return has(key) ? get_double(key) : fallback;
}

std::int64_t Scene::get_int(const std::string& key) const {
    return typed(*this, *impl_, key, "an integer", [](const toml::node& v) -> std::int64_t {
        if (const auto i = v.value_exact<std::int64_t>()) return *i;
        throw std::invalid_argument("not an integer");
    });
}

std::int64_t Scene::get_int(const std::string& key, std::int64_t fallback) const {
    return has(key) ? get_int(key) : fallback;
}

bool Scene::get_bool(const std::string& key, bool fallback) const {
    if (!has(key)) return fallback;
    return typed(*this, *impl_, key, "true or false", [](const toml::node& v) -> bool {
        if (const auto b = v.value_exact<bool>()) return *b;
        throw std::invalid_argument("not a boolean");
    });
}

std::string Scene::get_string(const std::string& key) const {
    return typed(*this, *impl_, key, "a string", [](const toml::node& v) -> std::string {
        if (const auto s = v.value_exact<std::string>()) return *s;
        throw std::invalid_argument("not a string");
    });
}

std::string Scene::get_string(const std::string& key, const std::string& fallback) const {
    return has(key) ? get_string(key) : fallback;
}

std::vector<double> Scene::get_doubles(const std::string& key,
                                       const std::vector<double>& fallback) const {
    if (!has(key)) return fallback;
    return typed(*this, *impl_, key, "an array of numbers",
                 [](const toml::node& v) { return numbers(v, false); });
}

std::vector<double> Scene::get_numbers(const std::string& key,
                                       const std::vector<double>& fallback) const {
    if (!has(key)) return fallback;
    return typed(*this, *impl_, key, "a number or an array of numbers",
                 [](const toml::node& v) { return numbers(v, true); });
}

std::string Scene::require_one_of(const std::string& a, const std::string& b) const {
    const bool ha = has(a), hb = has(b);
    if (ha && hb) fail(b, "give either " + a + " or " + b + ", not both");
    if (!ha && !hb)
        throw InputError(impl_->name + ": missing required key " + a + " (or " + b + ")");
    return ha ? a : b;
}

void Scene::fail(const std::string& key, const std::string& message) const {
    const toml::node* v = lookup(impl_->root, key);
    if (!v) throw InputError(impl_->name + ": " + key + ": " + message);
    throw InputError(location_of(*impl_, *v) + ": " + key + " = " + show(*v) + ": " + message);
}

void Scene::finish() const {
    std::vector<std::pair<std::string, const toml::node*>> leaves;
    collect_leaves(impl_->root, "", leaves);
    std::vector<std::pair<std::size_t, std::string>> unused;
    for (const auto& [key, v] : leaves)
        if (!impl_->used.count(key)) unused.emplace_back(v->source().begin.line, key);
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

namespace {
// TOML text of the scene after --set, written here rather than by toml++'s formatter (whose
// width estimate for arrays of small floats is undefined behaviour in 3.3, found by
// tests/fuzz). Keys bare where TOML allows, strings escaped, floats round-trip.
std::string toml_key(std::string_view k) {
    const bool bare = !k.empty() && std::all_of(k.begin(), k.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
    });
    if (bare) return std::string(k);
    std::string out = "\"";
    for (char c : k) {
        if (c == '"' || c == '\\') out += '\\';
        out += c;
    }
    return out + "\"";
}

std::string toml_value(const toml::node& v) {
    if (const auto str = v.value_exact<std::string>()) {
        std::string out = "\"";
        for (unsigned char c : *str) {
            if (c == '"' || c == '\\') {
                out += '\\';
                out += static_cast<char>(c);
            } else if (c < 0x20 || c == 0x7f) {
                char buf[8];
                std::snprintf(buf, sizeof buf, "\\u%04X", c);
                out += buf;
            } else {
                out += static_cast<char>(c);
            }
        }
        return out + "\"";
    }
    if (const auto* a = v.as_array()) {
        std::string out = "[";
        for (std::size_t i = 0; i < a->size(); ++i) out += (i ? ", " : "") + toml_value(*a->get(i));
        return out + "]";
    }
    if (const auto* t = v.as_table()) {
        std::string out = "{";
        bool first = true;
        for (const auto& [k, child] : *t) {
            out += (first ? " " : ", ") + toml_key(k.str()) + " = " + toml_value(child);
            first = false;
        }
        return out + (first ? "}" : " }");
    }
    return show(v); // numbers, booleans, dates and times
}

void write_table(std::ostringstream& os, const toml::table& t, const std::string& prefix) {
    for (const auto& [k, v] : t)
        if (!v.is_table()) os << toml_key(k.str()) << " = " << toml_value(v) << "\n";
    for (const auto& [k, v] : t)
        if (const auto* sub = v.as_table()) {
            const std::string name =
                prefix.empty() ? toml_key(k.str()) : prefix + "." + toml_key(k.str());
            os << "\n[" << name << "]\n";
            write_table(os, *sub, name);
        }
}
} // namespace

std::string Scene::effective_text() const {
    std::ostringstream os;
    write_table(os, impl_->root, "");
    return os.str();
}

} // namespace granflow
