#pragma once
// The parts of the paw4d extension module, one registration function per area.
#include <pybind11/pybind11.h>

namespace paw4d::python {

void RegisterErrors(pybind11::module_& m);   // errors.cc: paw4d.Error and its subclasses
void RegisterKernels(pybind11::module_& m);  // kernels.cc: metrics on numpy arrays
void RegisterIo(pybind11::module_& m);       // io.cc: readers/writers of the toolkit's files
void RegisterEval(pybind11::module_& m);     // evaluate.cc: the protocol, prediction checks

}  // namespace paw4d::python
