// The Python module hype._hype (re-exported by the package hype): hype's planner from Python.
// docs/python.md is the user's guide; python/hype/__init__.pyi has the typed API.

#include <pybind11/pybind11.h>
#include <pybind11/stl/filesystem.h>

#include <filesystem>

#include <hype/core/error.hpp>

#include "common.hpp"

PYBIND11_MODULE(_hype, m) {
    namespace py = pybind11;
    m.doc() = "hype: hybrid motion planning with ego proposal-conditioned predictions (C++ core)";

    // hype's errors as Python users expect them: bad arguments as ValueError, unreadable files as
    // hype.ParseError (a ValueError), each with the C++ message.
    static py::exception<hype::parse_error> parse_error(m, "ParseError", PyExc_ValueError);
    parse_error.attr("__doc__") = "A file or document hype could not read; the message names the file and element.";
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const hype::parse_error& e) {
            parse_error(e.what());
        } catch (const hype::invalid_argument& e) {
            PyErr_SetString(PyExc_ValueError, e.what());
        }
    });

    hype::python::bind_scene(m);
    hype::python::bind_planner(m);
    hype::python::bind_runs(m);

    // The data folders (docs/python.md): the package points them at its own copies when it has them.
    m.def(
        "_use_package_data",
        [](const std::filesystem::path& models, const std::filesystem::path& scenes) {
            hype::python::package_data() = {models, scenes};
        },
        py::arg("models"), py::arg("scenes"), "Use these folders of weights and scenes (the installed package's).");
    m.def("_models_dir", [] { return hype::python::package_data().models; }, "The folder of the shipped weights.");
    m.def("_scenes_dir", [] { return hype::python::package_data().scenes; }, "The folder of the bundled scenes.");
}
