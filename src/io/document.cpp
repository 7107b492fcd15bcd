// Documents (include/vclay/document.h): the clay state as an OpenVDB file, saved atomically
// (temporary file + rename) and loaded back bit-exactly, with every problem a message.
#include "vclay/document.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <unistd.h>
#include <xxhash.h>
#include <nlohmann/json.hpp>
#include <openvdb/openvdb.h>
#include <openvdb/io/File.h>

#include "io/vdb_check.h"

namespace vclay {

std::vector<std::string> channel_grid_names(const Channel& c) {
  if (c.components == 1 || c.components == 3) return {c.name};
  std::vector<std::string> names;
  for (int k = 0; k < c.components; ++k) names.push_back(c.name + "_" + std::to_string(k));
  return names;
}

namespace {

using openvdb::Coord;
using openvdb::FloatGrid;
using openvdb::Vec3SGrid;
using openvdb::math::Transform;

constexpr int kMaxComponents = 64;   // components an extra channel may declare

void initialize_openvdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

// Voxel size h, index (i,j,k) at world h·(i+½, j+½, k+½): the cell centres.
Transform::Ptr cell_transform(double h) {
  Transform::Ptr t = Transform::createLinearTransform(h);
  t->postTranslate(openvdb::Vec3d(0.5 * h));
  return t;
}

// ---- saving ----

// A grid holding value_of(cell) at every cell with ρ > 0, `background` elsewhere.
template <class GridT, class F>
typename GridT::Ptr clay_grid(const State& s, const std::string& name, typename GridT::ValueType background, F value_of) {
  typename GridT::Ptr grid = GridT::create(background);
  grid->setName(name);
  grid->setTransform(cell_transform(s.grid.cell));
  typename GridT::Accessor acc = grid->getAccessor();
  const GridSpec& g = s.grid;
  for (int k = 0; k < g.size.z; ++k)
    for (int j = 0; j < g.size.y; ++j)
      for (int i = 0; i < g.size.x; ++i) {
        std::size_t c = g.index(i, j, k);
        if (s.density[c] > 0.0f) acc.setValue(Coord(i, j, k), value_of(c));
      }
  return grid;
}

openvdb::GridCPtrVec document_grids(const State& s) {
  openvdb::GridCPtrVec grids;
  FloatGrid::Ptr density = clay_grid<FloatGrid>(s, "density", 0.0f, [&](std::size_t c) { return s.density[c]; });
  density->setGridClass(openvdb::GRID_FOG_VOLUME);
  grids.push_back(density);
  for (const Channel& ch : s.channels) {
    const std::vector<std::string> names = channel_grid_names(ch);
    const std::vector<float>* p = &s.props[ch.first];
    if (ch.components == 3) {
      openvdb::Vec3s background(ch.default_value[0], ch.default_value[1], ch.default_value[2]);
      grids.push_back(clay_grid<Vec3SGrid>(s, names[0], background, [&](std::size_t c) {
        return openvdb::Vec3s(p[0][c], p[1][c], p[2][c]);
      }));
      continue;
    }
    for (int k = 0; k < ch.components; ++k)
      grids.push_back(clay_grid<FloatGrid>(s, names[k], ch.default_value[k], [&](std::size_t c) { return p[k][c]; }));
  }
  return grids;
}

// A digest of what a document stores and its loader gives back: the grid, the density of every
// cell, every property of the cells with ρ > 0 (the others read as their channel's default)
// and the stored setup. Saved with a document at rest, so that a loader can tell the clay is
// still the clay that was at rest under that setup (XXH3, 64 bits).
std::uint64_t content_digest(const State& s, const std::string& setup) {
  XXH3_state_t* h = XXH3_createState();
  XXH3_64bits_reset(h);
  const int size[3] = {s.grid.size.x, s.grid.size.y, s.grid.size.z};
  XXH3_64bits_update(h, size, sizeof size);
  XXH3_64bits_update(h, &s.grid.cell, sizeof s.grid.cell);
  XXH3_64bits_update(h, s.density.data(), s.density.size() * sizeof(float));
  const std::size_t nx = std::size_t(s.grid.size.x);
  std::vector<float> row(nx);
  for (const Channel& ch : s.channels)
    for (int k = 0; k < ch.components; ++k) {
      const std::vector<float>& p = s.props[std::size_t(ch.first + k)];
      for (std::size_t r = 0; r < s.density.size(); r += nx) {
        for (std::size_t i = 0; i < nx; ++i) row[i] = s.density[r + i] > 0.0f ? p[r + i] : ch.default_value[k];
        XXH3_64bits_update(h, row.data(), nx * sizeof(float));
      }
    }
  XXH3_64bits_update(h, setup.data(), setup.size());
  const std::uint64_t d = XXH3_64bits_digest(h);
  XXH3_freeState(h);
  return d;
}

std::string hex(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

openvdb::MetaMap document_metadata(const State& s, const DocumentExtras& extras) {
  nlohmann::json extra = nlohmann::json::array();
  for (std::size_t c = 2; c < s.channels.size(); ++c)
    extra.push_back({{"name", s.channels[c].name}, {"components", s.channels[c].components}});
  openvdb::MetaMap meta;
  meta.insertMeta("vclay_step", openvdb::Int32Metadata(s.step));
  meta.insertMeta("vclay_cell", openvdb::FloatMetadata(float(s.grid.cell)));
  meta.insertMeta("vclay_cell_exact", openvdb::DoubleMetadata(s.grid.cell));
  meta.insertMeta("vclay_grid_size", openvdb::Vec3IMetadata(openvdb::Vec3i(s.grid.size.x, s.grid.size.y, s.grid.size.z)));
  meta.insertMeta("vclay_initial_mass", openvdb::DoubleMetadata(s.initial_mass));
  meta.insertMeta("vclay_added", openvdb::DoubleMetadata(s.added));
  meta.insertMeta("vclay_removed", openvdb::DoubleMetadata(s.removed));
  meta.insertMeta("vclay_extra_channels", openvdb::StringMetadata(extra.dump()));
  if (extras.params) {
    // the scene's setup, in scene-format JSON (no clay: that is the grids)
    Scene scene;
    scene.grid = s.grid;
    scene.params = *extras.params;
    scene.extra_channels.assign(s.channels.begin() + 2, s.channels.end());
    scene.tools = extras.tools;
    const std::string setup = scene_setup_json(scene);
    meta.insertMeta("vclay_scene", openvdb::StringMetadata(setup));
    // at rest under this setup: the loader may skip waking the clay (load_document_full)
    if (extras.at_rest) {
      // the deform tools of the rest (their indices; the digest covers the whole setup)
      std::vector<int> deform;
      for (std::size_t t = 0; t < extras.tools.size(); ++t)
        if (extras.tools[t].active_at(s.step) && extras.tools[t].is_deform()) deform.push_back(int(t));
      const nlohmann::json rest = {{"digest", hex(content_digest(s, setup))}, {"tools", deform}};
      meta.insertMeta("vclay_at_rest", openvdb::StringMetadata(rest.dump()));
    }
  }
  if (extras.import_scale) meta.insertMeta("vclay_import_scale", openvdb::FloatMetadata(*extras.import_scale));
  return meta;
}

// ---- loading ----

// A problem with the document; load_document turns it into an InputError.
struct Problem {
  std::string message;
};

template <class MetaT>
auto metadata(const openvdb::MetaMap& meta, const std::string& name) {
  auto m = meta.getMetadata<MetaT>(name);
  if (!m) throw Problem{"missing or mistyped metadata '" + name + "' (expected " + MetaT::staticTypeName() +
                        "; is this a vclay document?)"};
  return m->value();
}

template <class GridT>
typename GridT::Ptr read_grid(openvdb::io::File& file, const std::string& name, const Transform& expected) {
  if (!file.hasGrid(name)) throw Problem{"missing grid '" + name + "'"};
  typename GridT::Ptr grid = openvdb::gridPtrCast<GridT>(file.readGrid(name));
  if (!grid) throw Problem{"grid '" + name + "' is not of type " + GridT::gridType()};
  if (grid->transform() != expected) throw Problem{"grid '" + name + "' does not map index (i,j,k) to the cell centres"};
  return grid;
}

bool finite(float v) { return std::isfinite(v); }
bool finite(const openvdb::Vec3s& v) { return finite(v[0]) && finite(v[1]) && finite(v[2]); }

// Calls set(cell, value) for every active value of `grid`, which must lie inside the cell grid.
template <class GridT, class F>
void read_active(const GridT& grid, const GridSpec& g, F set) {
  const openvdb::CoordBBox cells(Coord(0), Coord(g.size.x - 1, g.size.y - 1, g.size.z - 1));
  for (auto it = grid.cbeginValueOn(); it; ++it) {
    const openvdb::CoordBBox box = it.getBoundingBox();
    if (!cells.isInside(box)) throw Problem{"grid '" + grid.getName() + "' has active values outside the cell grid"};
    if (!finite(*it)) throw Problem{"grid '" + grid.getName() + "' holds a non-finite value"};
    for (int k = box.min().z(); k <= box.max().z(); ++k)
      for (int j = box.min().y(); j <= box.max().y(); ++j)
        for (int i = box.min().x(); i <= box.max().x(); ++i) set(g.index(i, j, k), *it);
  }
}

std::vector<Channel> extra_channels(const std::string& text) {
  const Problem bad{"metadata 'vclay_extra_channels' is not a list of {\"name\", \"components\"}"};
  nlohmann::json list = nlohmann::json::parse(text, nullptr, false);
  if (!list.is_array()) throw bad;
  std::vector<Channel> channels;
  for (const nlohmann::json& c : list) {
    if (!c.is_object() || !c.contains("name") || !c["name"].is_string() || c["name"].get_ref<const std::string&>().empty() ||
        !c.contains("components") || !c["components"].is_number_integer())
      throw bad;
    int components = c["components"].get<int>();
    if (components < 1 || components > kMaxComponents) throw bad;
    channels.push_back(Channel{c["name"].get<std::string>(), components, std::vector<float>(components, 0.0f), 0});
  }
  return channels;
}

// Reads channel `c` of `s` (laid out by make_state); its default becomes the grids' background.
void read_channel(openvdb::io::File& file, const Transform& t, State& s, Channel& c) {
  const std::vector<std::string> names = channel_grid_names(c);
  std::vector<float>* p = &s.props[c.first];
  if (c.components == 3) {
    Vec3SGrid::Ptr grid = read_grid<Vec3SGrid>(file, names[0], t);
    if (!finite(grid->background())) throw Problem{"grid '" + names[0] + "' has a non-finite background"};
    for (int k = 0; k < 3; ++k) {
      c.default_value[k] = grid->background()[k];
      std::fill(p[k].begin(), p[k].end(), c.default_value[k]);
    }
    read_active(*grid, s.grid, [&](std::size_t cell, const openvdb::Vec3s& v) {
      for (int k = 0; k < 3; ++k) p[k][cell] = v[k];
    });
    return;
  }
  for (int k = 0; k < c.components; ++k) {
    FloatGrid::Ptr grid = read_grid<FloatGrid>(file, names[k], t);
    if (!finite(grid->background())) throw Problem{"grid '" + names[k] + "' has a non-finite background"};
    c.default_value[k] = grid->background();
    std::fill(p[k].begin(), p[k].end(), c.default_value[k]);
    read_active(*grid, s.grid, [&](std::size_t cell, float v) { p[k][cell] = v; });
  }
}

// The parameters, tools and import scale in the file's metadata, checked against the state.
DocumentExtras read_extras(const openvdb::MetaMap& meta, const State& s, const std::string& path) {
  DocumentExtras x;
  if (meta["vclay_import_scale"]) {
    x.import_scale = metadata<openvdb::FloatMetadata>(meta, "vclay_import_scale");
    if (!(std::isfinite(*x.import_scale) && *x.import_scale > 0.0f))
      throw Problem{"metadata 'vclay_import_scale' is not a positive number"};
  }
  if (!meta["vclay_scene"]) return x;
  const std::string text = metadata<openvdb::StringMetadata>(meta, "vclay_scene");
  // a setup only: clay entries could name other files, and a document never writes them
  const nlohmann::json setup = nlohmann::json::parse(text, nullptr, false);
  if (setup.is_object() && setup.contains("clay")) throw Problem{"metadata 'vclay_scene' holds clay (a document's setup has none)"};
  Result<Scene> r = parse_scene(text, path);
  if (const InputError* e = std::get_if<InputError>(&r))
    throw Problem{"metadata 'vclay_scene': " + (e->where.empty() ? "" : e->where + ": ") + e->message};
  const Scene& scene = std::get<Scene>(r);
  bool same = scene.grid.size == s.grid.size && scene.grid.cell == s.grid.cell && scene.extra_channels.size() + 2 == s.channels.size();
  for (std::size_t c = 0; same && c < scene.extra_channels.size(); ++c)
    same = scene.extra_channels[c].name == s.channels[c + 2].name && scene.extra_channels[c].components == s.channels[c + 2].components;
  if (!same) throw Problem{"metadata 'vclay_scene' describes another grid or other channels than the document's"};
  x.params = scene.params;
  x.tools = scene.tools;
  return x;
}

// "(i, j, k)" of a cell index.
std::string cell_name(const GridSpec& g, std::size_t c) {
  const std::size_t nx = std::size_t(g.size.x), ny = std::size_t(g.size.y);
  return "(" + std::to_string(c % nx) + ", " + std::to_string((c / nx) % ny) + ", " + std::to_string(c / (nx * ny)) + ")";
}

State read_document(openvdb::io::File& file) {
  const openvdb::MetaMap::Ptr meta = file.getMetadata();
  GridSpec g;
  const openvdb::Vec3i size = metadata<openvdb::Vec3IMetadata>(*meta, "vclay_grid_size");
  for (int a = 0; a < 3; ++a) {
    if (size[a] < 1 || size[a] > kMaxGridAxis)
      throw Problem{"absurd grid size " + std::to_string(size[0]) + "×" + std::to_string(size[1]) + "×" +
                    std::to_string(size[2]) + " (1 to " + std::to_string(kMaxGridAxis) + " cells per axis)"};
    g.size[a] = size[a];
  }
  // the cell edge: exact in vclay_cell_exact, rounded to float in vclay_cell (for other readers)
  g.cell = metadata<openvdb::DoubleMetadata>(*meta, "vclay_cell_exact");
  if (!(std::isfinite(g.cell) && g.cell > 0.0) || float(g.cell) != metadata<openvdb::FloatMetadata>(*meta, "vclay_cell"))
    throw Problem{"metadata 'vclay_cell_exact' is not a positive cell size matching 'vclay_cell'"};
  const Transform::Ptr t = cell_transform(g.cell);

  State s = make_state(g, extra_channels(metadata<openvdb::StringMetadata>(*meta, "vclay_extra_channels")));
  s.step = metadata<openvdb::Int32Metadata>(*meta, "vclay_step");
  if (s.step < 0) throw Problem{"metadata 'vclay_step' is negative"};
  s.initial_mass = metadata<openvdb::DoubleMetadata>(*meta, "vclay_initial_mass");
  s.added = metadata<openvdb::DoubleMetadata>(*meta, "vclay_added");
  s.removed = metadata<openvdb::DoubleMetadata>(*meta, "vclay_removed");

  FloatGrid::Ptr density = read_grid<FloatGrid>(file, "density", *t);
  read_active(*density, g, [&](std::size_t cell, float v) {
    // a cell holds 1; a step may leave a little more for a while, never twice as much
    if (!(v >= 0.0f && v <= 2.0f))
      throw Problem{std::string("grid 'density' holds ") + (v < 0.0f ? "a negative density " : "a density above 2, ") +
                    std::to_string(v) + ", at cell " + cell_name(g, cell) + ": expected a density in [0, 2] (a cell holds 1)"};
    s.density[cell] = v;
  });
  for (Channel& c : s.channels) read_channel(file, *t, s, c);
  // fluidity is the share of water: 1 would make a cell that transmits nothing and stops
  // no tool's motion (the pseudo-distance's premise), so [0, 1)
  const std::vector<float>& f = s.props[kFluidity];
  for (std::size_t cell = 0; cell < f.size(); ++cell)
    if (!(f[cell] >= 0.0f && f[cell] < 1.0f))
      throw Problem{"grid 'fluidity' holds " + std::to_string(f[cell]) + " at cell " + cell_name(g, cell) +
                    (s.density[cell] > 0.0f ? "" : " (its background)") + ": expected a fluidity in [0, 1)"};
  return s;
}

// A document saved at rest (`vclay_at_rest`) whose clay and setup still match its digest
// opens at rest: the next step with the same static deform tools is skipped, and nothing
// wakes until a tool or an edit does. A marker that does not parse or does not match is
// ignored (the clay then wakes whole, as for any document): it is an optimisation only.
bool opens_at_rest(const openvdb::MetaMap& meta, const State& s) {
  const auto rest_meta = meta.getMetadata<openvdb::StringMetadata>("vclay_at_rest");
  const auto setup_meta = meta.getMetadata<openvdb::StringMetadata>("vclay_scene");
  if (!rest_meta || !setup_meta) return false;
  const nlohmann::json rest = nlohmann::json::parse(rest_meta->value(), nullptr, false);
  if (!rest.is_object() || !rest.contains("digest") || !rest["digest"].is_string() || !rest.contains("tools") ||
      !rest["tools"].is_array())
    return false;
  for (const nlohmann::json& t : rest["tools"])
    if (!t.is_number_integer() || t.get<long long>() < 0 || t.get<long long>() > 1000000) return false;
  return rest["digest"].get<std::string>() == hex(content_digest(s, setup_meta->value()));
}

}  // namespace

std::string save_document(const State& s, const std::string& path, const DocumentExtras& extras) {
  initialize_openvdb();
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  try {
    openvdb::io::File file(tmp);
    file.write(document_grids(s), document_metadata(s, extras));
    file.close();
  } catch (const std::exception& e) {
    std::remove(tmp.c_str());
    return "cannot write " + path + ": " + e.what();
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    return "cannot write " + path + ": " + std::strerror(err);
  }
  return {};
}

Result<State> load_document(const std::string& path) {
  Result<Document> d = load_document_full(path);
  if (const InputError* e = std::get_if<InputError>(&d)) return *e;
  // without the stored setup the caller steps it with its own: the rest need not hold
  return std::move(std::get<Document>(d).state);
}

Result<Document> load_document_full(const std::string& path) {
  initialize_openvdb();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return InputError{path, "", "no such file"};
  if (!std::filesystem::is_regular_file(path, ec)) return InputError{path, "", "not a regular file"};
  // OpenVDB 10.0 trusts the sizes in a file: its structure is checked first (vdb_check.h)
  if (std::optional<InputError> bad = check_vdb_file(path)) return *bad;
  openvdb::io::File file(path);
  try {
    file.open(false);
  } catch (const std::exception& e) {
    return InputError{path, "", std::string("not an OpenVDB file (") + e.what() + ")"};
  }
  try {
    Document d{read_document(file), {}};
    d.extras = read_extras(*file.getMetadata(), d.state, path);
    d.at_rest = opens_at_rest(*file.getMetadata(), d.state);
    return d;
  } catch (const Problem& p) {
    return InputError{path, "", p.message};
  } catch (const std::exception& e) {
    return InputError{path, "", std::string("cannot read: ") + e.what()};
  }
}

}  // namespace vclay
