// The paw4d._paw4d extension module: the toolkit's libraries from Python. The public API is the
// Python package paw4d (python/paw4d/__init__.py), which re-exports these functions.
#include "python/src/bindings.h"

PYBIND11_MODULE(_paw4d, m) {
  m.doc() = "C++ core of the paw4d package (pybind11); use `import paw4d`.";
  paw4d::python::RegisterErrors(m);
  paw4d::python::RegisterKernels(m);
  paw4d::python::RegisterIo(m);
  paw4d::python::RegisterEval(m);
}
