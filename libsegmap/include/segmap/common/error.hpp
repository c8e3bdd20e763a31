#pragma once
// Errors thrown by libsegmap. Messages are meant for the person running the
// program: they name the file (and line or byte offset) and the problem.

#include <stdexcept>
#include <string>

namespace segmap {

/// Base class of every error libsegmap throws on purpose.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Bad or missing input data (files, scans, poses, labels, models).
class InputError : public Error {
 public:
  using Error::Error;
};

/// A configuration that cannot be used: unknown key, wrong type, out of range.
class ConfigError : public Error {
 public:
  using Error::Error;
};

/// Writing an output failed (disk full, permissions, ...).
class OutputError : public Error {
 public:
  using Error::Error;
};

}  // namespace segmap
