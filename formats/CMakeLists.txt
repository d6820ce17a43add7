# paw4d::formats: readers and writers of the documented directory formats (docs/formats/), the
# format version constants and the dataset layout. Depends on paw4d::core and paw4d::geometry.
paw4d_add_library(formats
  SOURCES dataset.cc manifest_file.cc prediction.cc priors.cc
  PUBLIC_DEPS paw4d::core paw4d::geometry)
