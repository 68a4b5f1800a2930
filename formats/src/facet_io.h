// The facet record shared by dataset.json (mirrors.layout) and truth.json (facets).
#pragma once

#include "json_reader.h"
#include "lfsim/formats/dataset.h"

namespace lfsim::formats::detail {

FacetNominal read_facet(const JsonReader& r, const Json& f, const std::string& path);
Json facet_json(const FacetNominal& f);

}  // namespace lfsim::formats::detail
