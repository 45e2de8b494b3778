#pragma once
/// \file
/// Exception types thrown by hype. Every error carries a message that names what was wrong
/// (the parameter, the file and element, the tensor) and what was expected.

#include <cmath>
#include <stdexcept>
#include <string>

namespace hype {

/// A configuration value or function argument is out of its documented domain.
class invalid_argument : public std::invalid_argument {
public:
    using std::invalid_argument::invalid_argument;
};

/// A file or byte stream could not be read or does not have the expected structure.
class parse_error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// The argument checks every module uses (public: any module may call them).

/// Throws hype::invalid_argument with `what` unless `ok` (a literal: nothing is built when `ok`).
inline void require(bool ok, const char* what) {
    if (!ok) [[unlikely]]
        throw invalid_argument(what);
}

/// Throws unless `v` is finite; `name` is used in the message.
inline void require_finite(double v, const char* name) {
    if (!std::isfinite(v)) [[unlikely]]
        throw invalid_argument(std::string(name) + " must be finite, got " + std::to_string(v));
}

/// Throws unless `v > 0` and finite.
inline void require_positive(double v, const char* name) {
    if (!(std::isfinite(v) && v > 0.0)) [[unlikely]]
        throw invalid_argument(std::string(name) + " must be positive and finite, got " + std::to_string(v));
}

/// Throws unless `v >= 0` and finite.
inline void require_non_negative(double v, const char* name) {
    if (!(std::isfinite(v) && v >= 0.0)) [[unlikely]]
        throw invalid_argument(std::string(name) + " must be non-negative and finite, got " + std::to_string(v));
}

}  // namespace hype
