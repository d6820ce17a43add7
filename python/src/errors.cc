// Toolkit errors as Python exceptions. Each paw4d::Error becomes an instance of the matching
// paw4d exception class whose str() is the toolkit's one-line message ("file: problem (hint)")
// and which carries .file, .problem and .hint. The classes also derive from the closest Python
// built-in (OSError, ValueError) so that ordinary `except ValueError:` code catches them.
#include "core/errors.h"
#include "python/src/bindings.h"

namespace paw4d::python {

namespace py = pybind11;

namespace {

struct ErrorClasses {
  py::object error, io, format, value, usage, internal;
};

ErrorClasses& Classes() {
  static ErrorClasses* classes = new ErrorClasses;  // lives as long as the interpreter
  return *classes;
}

py::object MakeClass(py::module_& m, const char* name, const char* doc, py::tuple bases) {
  const std::string qualified = std::string("paw4d.") + name;
  PyObject* cls = PyErr_NewExceptionWithDoc(qualified.c_str(), doc, bases.ptr(), nullptr);
  if (!cls) throw py::error_already_set();
  py::object object = py::reinterpret_steal<py::object>(cls);
  m.attr(name) = object;
  return object;
}

void Raise(const py::object& cls, const Error& e) {
  py::object instance = cls(e.OneLine());
  instance.attr("file") = e.file();
  instance.attr("problem") = e.problem();
  instance.attr("hint") = e.hint();
  PyErr_SetObject(cls.ptr(), instance.ptr());
}

}  // namespace

void RegisterErrors(py::module_& m) {
  ErrorClasses& c = Classes();
  const py::object runtime_error = py::reinterpret_borrow<py::object>(PyExc_RuntimeError);
  const py::object os_error = py::reinterpret_borrow<py::object>(PyExc_OSError);
  const py::object value_error = py::reinterpret_borrow<py::object>(PyExc_ValueError);
  c.error = MakeClass(m, "Error",
                      "Base of every paw4d error. str(e) is the toolkit's one-line message 'file: problem (hint)'; "
                      "e.file, e.problem, e.hint hold its parts.",
                      py::make_tuple(runtime_error));
  c.io = MakeClass(m, "IoError", "A file could not be opened, read, written or renamed.",
                   py::make_tuple(c.error, os_error));
  c.format = MakeClass(m, "FormatError",
                       "A file was read but its content is not what its format says (size, header, keys, version).",
                       py::make_tuple(c.error, value_error));
  c.value = MakeClass(m, "InvalidValueError",
                      "An argument or value is out of its allowed range (shape, dtype, NaN, index, option value).",
                      py::make_tuple(c.error, value_error));
  c.usage = MakeClass(m, "UsageError", "An option is wrong (unknown value, out of range).",
                      py::make_tuple(c.error, value_error));
  c.internal = MakeClass(m, "InternalError", "A broken internal invariant: a bug in the toolkit, please report it.",
                         py::make_tuple(c.error));

  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const IoError& e) {
      Raise(Classes().io, e);
    } catch (const FormatError& e) {
      Raise(Classes().format, e);
    } catch (const ValueError& e) {
      Raise(Classes().value, e);
    } catch (const UsageError& e) {
      Raise(Classes().usage, e);
    } catch (const InternalError& e) {
      Raise(Classes().internal, e);
    } catch (const Error& e) {
      Raise(Classes().error, e);
    }
  });
}

}  // namespace paw4d::python
