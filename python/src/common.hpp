#pragma once
// Shared pieces of the Python module's translation units: the Python-side case (a planning case with
// the scene it points into kept alive), array helpers, and the registration functions of each unit.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <cstddef>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <hype/core/error.hpp>
#include <hype/core/types.hpp>
#include <hype/planner/network_planner.hpp>
#include <hype/scene/route.hpp>
#include <hype/scene/scene.hpp>

namespace hype::python {

namespace py = pybind11;

/// A planning case for Python: hype::planning_case points into its scene, so the case holds the scene.
struct py_case {
    std::shared_ptr<const scene> sc;
    planning_case c;
    std::optional<std::size_t> problem;  ///< the planning problem (index into sc->problems) of Scene.problem_case
};

/// A read-only numpy view of `n` floats (or doubles) at `data`, shaped `shape`, that keeps `owner`
/// alive. No copy: the view is valid as long as the memory is (documented where it is returned).
template <class T>
[[nodiscard]] py::array readonly_view(const T* data, std::vector<py::ssize_t> shape, py::handle owner) {
    std::vector<py::ssize_t> strides(shape.size());
    py::ssize_t s = static_cast<py::ssize_t>(sizeof(T));
    for (std::size_t i = shape.size(); i-- > 0;) {
        strides[i] = s;
        s *= shape[i];
    }
    py::array a(py::dtype::of<T>(), std::move(shape), std::move(strides), data, owner);
    a.attr("setflags")(py::arg("write") = false);
    return a;
}

/// An (N, 7) float64 array of states: t, x, y, heading, speed, acceleration, steering (t = i * dt).
[[nodiscard]] inline py::array_t<double> states_array(const std::vector<ego_state>& states, double dt) {
    py::array_t<double> a({static_cast<py::ssize_t>(states.size()), py::ssize_t{7}});
    auto m = a.mutable_unchecked<2>();
    for (std::size_t i = 0; i < states.size(); ++i) {
        const ego_state& s = states[i];
        const auto r = static_cast<py::ssize_t>(i);
        m(r, 0) = dt * static_cast<double>(i);
        m(r, 1) = s.x;
        m(r, 2) = s.y;
        m(r, 3) = s.heading;
        m(r, 4) = s.speed;
        m(r, 5) = s.accel;
        m(r, 6) = s.steer;
    }
    return a;
}

/// True if `arr` holds T's dtype by numpy's equality (a float64 tagged with metadata is float64, a
/// byte-swapped one is not), not by the identity of the dtype object.
template <class T>
[[nodiscard]] bool has_dtype(const py::array& arr) {
    return arr.dtype().equal(py::dtype::of<T>());
}

/// The shape of `arr` as Python prints it: "(31, 2)", "(5,)", "()".
[[nodiscard]] inline std::string shape_string(const py::array& arr) {
    std::string s = "(";
    for (py::ssize_t i = 0; i < arr.ndim(); ++i) s += (i ? ", " : "") + std::to_string(arr.shape(i));
    return s + (arr.ndim() == 1 ? ",)" : ")");
}

/// The states of an (N, 7) plan array (t, x, y, heading, speed, acceleration, steering; the last three
/// may be left off) or an (N, 3..6) array of x, y, heading[, speed, acceleration, steering]
/// (`time_column` false). Checks dtype, shape and finiteness; `what` names the argument in the error.
[[nodiscard]] inline std::vector<ego_state> states_from_array(const py::handle& obj, bool time_column, const std::string& what) {
    if (!py::isinstance<py::array>(obj)) throw invalid_argument(what + ": expected a numpy array");
    const py::array arr = py::reinterpret_borrow<py::array>(obj);
    if (!has_dtype<double>(arr)) throw invalid_argument(what + ": dtype must be float64, got " + std::string(py::str(arr.dtype())));
    const std::size_t first = time_column ? 1 : 0;
    if (arr.ndim() != 2 || arr.shape(1) < static_cast<py::ssize_t>(first + 3) || arr.shape(1) > static_cast<py::ssize_t>(first + 6))
        throw invalid_argument(what + ": shape must be (N, " + (time_column ? "4..7)" : "3..6)") + ", got " + shape_string(arr));
    const auto v = arr.unchecked<double, 2>();
    std::vector<ego_state> out(static_cast<std::size_t>(arr.shape(0)));
    for (py::ssize_t i = 0; i < arr.shape(0); ++i) {
        double f[6] = {0, 0, 0, 0, 0, 0};
        for (py::ssize_t j = static_cast<py::ssize_t>(first); j < arr.shape(1); ++j) {
            const double x = v(i, j);
            if (!std::isfinite(x))
                throw invalid_argument(what + ": element (" + std::to_string(i) + ", " + std::to_string(j) + ") is not finite");
            f[j - static_cast<py::ssize_t>(first)] = x;
        }
        out[static_cast<std::size_t>(i)] = {f[0], f[1], f[2], f[3], f[4], f[5]};
    }
    return out;
}

/// The folders of the shipped weights and the bundled scenes: those of the source tree the module was
/// built from (HYPE_MODELS_DIR, HYPE_DATA_DIR), or, once the package says so (_use_package_data), those
/// installed inside the package.
struct data_dirs {
    std::filesystem::path models = std::filesystem::path(HYPE_MODELS_DIR) / network_files::shipped_folder;
    std::filesystem::path scenes = std::filesystem::path(HYPE_DATA_DIR) / "commonroad";
};
inline data_dirs& package_data() {
    static data_dirs d;
    return d;
}

void bind_scene(py::module_& m);
void bind_planner(py::module_& m);
void bind_runs(py::module_& m);

}  // namespace hype::python
