#pragma once
// A scene: one TOML file describing one run, read strictly. Every key a module reads is marked
// as used; finish() then rejects any key nobody read (a misspelt key is an error, never
// silently ignored). Errors are one line: "file:line: key = value: what is wrong".
// This file and src/scene.cpp are the only users of toml++.

#include "granflow/input_error.hpp"

#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace granflow {

class Scene {
  public:
    // overrides: "section.key=value" strings (the CLI's --set), value in TOML syntax; a bare
    // word that is not valid TOML is taken as a string.
    static Scene from_file(const std::string& path, const std::vector<std::string>& overrides = {});
    static Scene from_string(const std::string& text, const std::string& name = "<scene>",
                             const std::vector<std::string>& overrides = {});

    bool has(const std::string& key) const;
    // Present and a TOML string (for keys that take a number or a word, e.g. "auto").
    bool is_string(const std::string& key) const;

    double get_double(const std::string& key) const;
    double get_double(const std::string& key, double fallback) const;
    std::int64_t get_int(const std::string& key) const;
    std::int64_t get_int(const std::string& key, std::int64_t fallback) const;
    bool get_bool(const std::string& key, bool fallback) const;
    std::string get_string(const std::string& key) const;
    std::string get_string(const std::string& key, const std::string& fallback) const;
    std::vector<double> get_doubles(const std::string& key,
                                    const std::vector<double>& fallback) const;
    // One number or an array of numbers (a grid given for all axes or per axis).
    std::vector<double> get_numbers(const std::string& key,
                                    const std::vector<double>& fallback) const;

    // Exactly one of the keys must be present; returns which.
    std::string require_one_of(const std::string& a, const std::string& b) const;

    // Throws InputError "file:line: key = value: message".
    [[noreturn]] void fail(const std::string& key, const std::string& message) const;
    // Throws InputError for the first key (in file order) that no getter asked for.
    void finish() const;

    const std::string& name() const;
    const std::string& text() const;    // the file as written
    std::string effective_text() const; // after --set overrides, as TOML
    const std::vector<std::string>& overrides() const;

    struct Impl;

  private:
    std::shared_ptr<Impl> impl_;
};

} // namespace granflow
