#include "scene.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <system_error>
#include <type_traits>

#include <nlohmann/json.hpp>

#include <simffd/error.hpp>

namespace simffd::app {

using nlohmann::json;

Scene builtin_scene(const std::string& name) {
    Scene s;
    s.name = name;
    if (name == "match") {
        s.model = Model::match;
        // Library defaults for the match (alpha, beta, thresholds). The bend itself stretches
        // no spring beyond (1+τ) (pivots moved toward the cooler side, docs/design.md §4); the
        // relaxation keeps 512 iterations for what else may stretch (the 84-vertex lattice
        // relaxes in one dispatch, §6).
        s.deformer.relax.iterations = 512;
        // The thin match saturates the bend-strain limit, so its look is this value's: 0.15
        // keeps its tip angle within 3.3° of what it was before the pivot moved toward the
        // cooler side (docs/design.md §4). User meshes (--mesh) get the library's, 0.3.
        s.deformer.match.max_bend_strain = 0.15f;
        s.camera.margin = 1.2f;
        s.camera.target_offset = {0.0f, 0.0f, 0.3f};
    } else if (name == "sheet") {
        s.model = Model::sheet;
        s.mesh.target_vertices = 20000;
        // A thin sheet: the flame below barely reaches the other face.
        s.burn.plume_drop = 0.01f;
        // Local hinge folds at any angle (docs/sheet_models.md: they crumple the paper next to
        // the fire and leave the rest flat); a fold sinks its window so that it dimples rather
        // than lifts the burning paper off its flame. Enough Jacobi iterations to end near (1+τ).
        SheetParams& p = s.deformer.sheet;
        p.fold_mode = FoldMode::hinge;
        p.axis_policy = FoldAxisPolicy::angle;
        p.lift = 28.0f;
        p.max_fold = 0.04f;
        p.falloff = 2.5f;
        p.reach = 2.5f;
        p.sink = 1.0f;
        p.alpha = 0.002f;
        p.beta = 2.5f;
        s.deformer.relax.iterations = 128;
        s.deformer.padding = 0.04f;  // a thicker lattice: hinge creases invert no tetrahedra
        s.camera.azimuth_deg = -60.0f;
        s.camera.elevation_deg = 40.0f;
        s.camera.margin = 1.25f;
        s.camera.target_offset = {0.0f, 0.0f, 0.15f};
    } else if (name == "highlight") {
        // No fire: the built-in ridged sphere shows its height, eased in over 8 s of 12; the
        // relaxation only guards against a runaway (growth is the point: τ = e^{g/2}·1.5 − 1).
        s.model = Model::highlight;
        s.mesh.target_vertices = 6000;
        // The library's 8³ cells and 3³ mean: finer lattices shear neighbouring lines apart
        // and turn tets inside out on sparse meshes (docs/design.md §11 has the measurements).
        s.deformer.highlight.gain = 1.2f;
        s.deformer.highlight.ramp_time = 8.0f;
        s.deformer.relax.tau = 1.8f;
        s.field = "height";
        s.run.frames = 60;
        s.run.dt = 0.2f;
        s.camera.elevation_deg = 8.0f;
        s.camera.margin = 1.35f;
    } else if (name == "metal") {
        // A steel bar held at x = 0 with a 3 kg weight hung from its free end, heated from
        // below by a torch that travels from 2.5 to 5.5 cm over 12 s (docs/design.md §12).
        s.model = Model::metal;
        s.mesh.target_vertices = 6000;
        s.deformer.metal.tip_load = 3.0f;
        s.deformer.relax.iterations = 128;
        s.burn.heating_only = true;
        s.burn.diffusivity = 0.12f;   // cm²/s: steel's ~1.2e-5 m²/s
        s.burn.cooling_rate = 0.02f;  // 1/s: a bar in still air
        s.ignition.auto_point = false;
        burn::Ignition& torch = s.ignition.ignition;
        torch.point = {2.5f, 0.0f, -0.9f};
        torch.path_end = {5.5f, 0.0f, -0.9f};
        torch.travel_time = 12.0f;
        torch.radius = 0.6f;
        torch.temperature = 1750.0f;
        torch.duration = 12.0f;
        torch.heat_transfer = 1.5f;
        s.run.frames = 60;
        s.camera.elevation_deg = 8.0f;
        s.camera.margin = 0.85f;
        s.camera.target_offset = {0.0f, 0.0f, -0.25f};
    } else {
        throw Error("unknown built-in scene '" + name + "' (expected match, sheet, highlight or metal)");
    }
    return s;
}

namespace {

// ---- enums as strings -------------------------------------------------------------------
template <class E>
struct EnumNames;
template <>
struct EnumNames<Model> {
    static constexpr std::pair<Model, const char*> v[] = {{Model::match, "match"},
                                                          {Model::sheet, "sheet"},
                                                          {Model::highlight, "highlight"},
                                                          {Model::metal, "metal"}};
};
template <>
struct EnumNames<Anchor> {
    static constexpr std::pair<Anchor, const char*> v[] = {
        {Anchor::start, "start"}, {Anchor::end, "end"}, {Anchor::middle, "middle"}};
};
template <>
struct EnumNames<FoldWindow> {
    static constexpr std::pair<FoldWindow, const char*> v[] = {
        {FoldWindow::cosine, "cosine"}, {FoldWindow::gaussian, "gaussian"}};
};
template <>
struct EnumNames<FoldAxisPolicy> {
    static constexpr std::pair<FoldAxisPolicy, const char*> v[] = {
        {FoldAxisPolicy::alternate, "alternate"},
        {FoldAxisPolicy::x, "x"},
        {FoldAxisPolicy::y, "y"},
        {FoldAxisPolicy::random, "random"},
        {FoldAxisPolicy::angle, "angle"}};
};
template <>
struct EnumNames<NormalMode> {
    static constexpr std::pair<NormalMode, const char*> v[] = {{NormalMode::smooth, "smooth"},
                                                               {NormalMode::tet, "tet"}};
};
template <>
struct EnumNames<FoldMode> {
    static constexpr std::pair<FoldMode, const char*> v[] = {{FoldMode::literal, "literal"},
                                                             {FoldMode::hinge, "hinge"}};
};
template <>
struct EnumNames<SheetMethod> {
    static constexpr std::pair<SheetMethod, const char*> v[] = {{SheetMethod::fold, "fold"},
                                                                {SheetMethod::springs, "springs"}};
};

template <class E>
std::string enum_name(E e) {
    for (auto& [value, name] : EnumNames<E>::v)
        if (value == e) return name;
    return "?";
}

// A float as the double of its shortest decimal (0.02f → 0.02, not 0.019999999552965164),
// so that the JSON prints what was written and parses back to the same float.
double shortest_double(float f) {
    char text[32];
    const auto written = std::to_chars(text, text + sizeof text, f);
    double d = 0.0;
    const auto parsed = std::from_chars(text, written.ptr, d);
    if (written.ec != std::errc() || parsed.ec != std::errc() || float(d) != f) return double(f);
    return d;
}

// ---- writing ------------------------------------------------------------------------------
class Writer {
public:
    explicit Writer(json& j) : j_(j) { j_ = json::object(); }

    template <class T>
    void field(const char* k, const T& v) {
        j_[k] = value(v);
    }
    template <class F>
    void object(const char* k, F&& fields) {
        Writer w(j_[k]);
        fields(w);
    }

private:
    static double value(float v) { return shortest_double(v); }
    static json value(glm::vec3 v) { return json::array({value(v.x), value(v.y), value(v.z)}); }
    static json value(const glm::mat4& m) {
        json a = json::array();
        for (int i = 0; i < 16; ++i) a.push_back(value(m[i / 4][i % 4]));  // column-major
        return a;
    }
    template <class T>
    static json value(const T& v) {
        if constexpr (std::is_enum_v<T>)
            return enum_name(v);
        else
            return v;
    }

    json& j_;
};

// ---- reading with key-path errors and unknown-key checks --------------------------------
class Reader {
public:
    Reader(const json& j, std::string path) : j_(j), path_(std::move(path)) {
        if (!j_.is_object()) fail(path_.empty() ? "the scene must be a JSON object"
                                                : path_ + " must be an object");
    }
    ~Reader() noexcept(false) {
        if (std::uncaught_exceptions() > 0) return;
        for (auto it = j_.begin(); it != j_.end(); ++it)
            if (!used_.count(it.key()))
                fail("unknown key " + key_path(it.key()));
    }

    bool has(const std::string& k) const { return j_.contains(k); }
    const json* find(const std::string& k) {
        auto it = j_.find(k);
        if (it == j_.end()) return nullptr;
        used_.insert(k);
        return &*it;
    }
    Reader object(const std::string& k) {
        used_.insert(k);
        return Reader(j_.at(k), key_path(k));
    }

    void get(const std::string& k, float& v) {
        if (auto* x = find(k)) {
            if (!x->is_number()) fail(key_path(k) + " must be a number");
            v = finite_float(*x, k);
        }
    }
    void get(const std::string& k, int& v) {
        if (auto* x = find(k)) {
            if (!x->is_number_integer()) fail(key_path(k) + " must be an integer");
            long long i = x->get<long long>();
            if (i < INT32_MIN || i > INT32_MAX) fail(key_path(k) + " is out of range");
            v = int(i);
        }
    }
    void get(const std::string& k, std::uint32_t& v) {
        if (auto* x = find(k)) {
            if (!x->is_number_integer() || x->get<long long>() < 0 ||
                x->get<long long>() > UINT32_MAX)
                fail(key_path(k) + " must be an integer in 0..4294967295");
            v = std::uint32_t(x->get<long long>());
        }
    }
    void get(const std::string& k, std::size_t& v) {
        if (auto* x = find(k)) {
            if (!x->is_number_integer() || x->get<long long>() < 0)
                fail(key_path(k) + " must be a non-negative integer");
            v = std::size_t(x->get<long long>());
        }
    }
    void get(const std::string& k, bool& v) {
        if (auto* x = find(k)) {
            if (!x->is_boolean()) fail(key_path(k) + " must be true or false");
            v = x->get<bool>();
        }
    }
    void get(const std::string& k, std::string& v) {
        if (auto* x = find(k)) {
            if (!x->is_string()) fail(key_path(k) + " must be a string");
            v = x->get<std::string>();
        }
    }
    void get(const std::string& k, glm::vec3& v) {
        if (auto* x = find(k)) {
            if (!x->is_array() || x->size() != 3) fail(key_path(k) + " must be [x, y, z]");
            for (int i = 0; i < 3; ++i) {
                if (!(*x)[i].is_number()) fail(key_path(k) + " must be [x, y, z] numbers");
                v[i] = finite_float((*x)[i], k);
            }
        }
    }
    void get(const std::string& k, glm::mat4& m) {
        if (auto* x = find(k)) {
            if (!x->is_array() || x->size() != 16)
                fail(key_path(k) + " must be 16 numbers (column-major)");
            for (int i = 0; i < 16; ++i) {
                if (!(*x)[i].is_number()) fail(key_path(k) + " must be 16 numbers");
                m[i / 4][i % 4] = finite_float((*x)[i], k);
            }
        }
    }
    template <class E>
    void get_enum(const std::string& k, E& e) {
        if (auto* x = find(k)) {
            std::string names;
            if (x->is_string())
                for (auto& [value, name] : EnumNames<E>::v) {
                    if (x->get<std::string>() == name) {
                        e = value;
                        return;
                    }
                }
            for (auto& [value, name] : EnumNames<E>::v)
                names += (names.empty() ? "" : " | ") + std::string(name);
            fail(key_path(k) + " must be one of: " + names);
        }
    }

    // The interface describe_scene() uses (the same as Writer's).
    template <class T>
    void field(const char* k, T& v) {
        if constexpr (std::is_enum_v<T>)
            get_enum(k, v);
        else
            get(k, v);
    }
    template <class F>
    void object(const char* k, F&& fields) {
        if (!has(k)) return;
        Reader r = object(k);
        fields(r);
    }

    [[noreturn]] void fail(const std::string& what) const { throw Error("scene: " + what); }
    // JSON has no NaN/Inf, but 1e999 parses as Inf and 1e39 overflows a float: both are
    // errors naming the key, never a silent Inf.
    float finite_float(const json& x, const std::string& k) const {
        const double d = x.get<double>();
        const float f = float(d);
        if (!std::isfinite(d) || !std::isfinite(f))
            fail(key_path(k) + " must be finite (within ±3.4e38), got " + x.dump());
        return f;
    }
    std::string key_path(const std::string& k) const { return path_.empty() ? k : path_ + "." + k; }

private:
    const json& j_;
    std::string path_;
    std::set<std::string> used_;
};

// The scene's JSON schema (src/app/README.md), written once: scene_to_json walks it with a
// Writer, scene_from_json with a Reader (which rejects unknown keys and wrong types, naming
// the key path). `S` is Scene or const Scene.
template <class Io, class S>
void describe_scene(Io& io, S& s) {
    io.field("name", s.name);
    io.field("model", s.model);
    io.object("mesh", [&](auto& x) {
        x.field("file", s.mesh.file);
        x.field("target_vertices", s.mesh.target_vertices);
        x.field("normalize", s.mesh.normalize);
    });
    auto& d = s.deformer;
    io.object("deformer", [&](auto& x) {
        x.field("padding", d.padding);
        x.field("explicit_frame", d.explicit_frame);
        x.object("frame", [&](auto& f) {
            f.field("origin", d.frame.origin);
            f.field("x", d.frame.x);
            f.field("y", d.frame.y);
            f.field("z", d.frame.z);
        });
        x.field("object_to_world", d.object_to_world);
        x.field("threads", d.threads);
        x.field("normals", d.normals);
        x.object("match", [&](auto& m) {
            m.field("cells", d.match.cells);
            m.field("alpha", d.match.alpha);
            m.field("beta", d.match.beta);
            m.field("temperature_threshold", d.match.temperature_threshold);
            m.field("pyrolysis_threshold", d.match.pyrolysis_threshold);
            m.field("max_angle", d.match.max_angle);
            m.field("max_bend_strain", d.match.max_bend_strain);
            m.field("instantaneous", d.match.instantaneous);
            m.field("anchor", d.match.anchor);
        });
        x.object("sheet", [&](auto& p) {
            p.field("cells_x", d.sheet.cells_x);
            p.field("cells_y", d.sheet.cells_y);
            p.field("alpha", d.sheet.alpha);
            p.field("beta", d.sheet.beta);
            p.field("temperature_threshold", d.sheet.temperature_threshold);
            p.field("pyrolysis_threshold", d.sheet.pyrolysis_threshold);
            p.field("max_fold", d.sheet.max_fold);
            p.field("instantaneous", d.sheet.instantaneous);
            p.field("lift", d.sheet.lift);
            p.field("pull", d.sheet.pull);
            p.field("falloff", d.sheet.falloff);
            p.field("window", d.sheet.window);
            p.field("axis_policy", d.sheet.axis_policy);
            p.field("seed", d.sheet.seed);
            p.field("method", d.sheet.method);
            p.field("fold_mode", d.sheet.fold_mode);
            p.field("reach", d.sheet.reach);
            p.field("sink", d.sheet.sink);
            p.field("contraction", d.sheet.contraction);
            p.field("max_contraction", d.sheet.max_contraction);
            p.field("spring_iterations", d.sheet.spring_iterations);
        });
        x.object("relax", [&](auto& r) {
            r.field("tau", d.relax.tau);
            r.field("omega", d.relax.omega);
            r.field("iterations", d.relax.iterations);
        });
        x.object("highlight", [&](auto& h) {
            h.field("cells_x", d.highlight.cells.x);
            h.field("cells_y", d.highlight.cells.y);
            h.field("cells_z", d.highlight.cells.z);
            h.field("gain", d.highlight.gain);
            h.field("radius", d.highlight.radius);
            h.field("ramp_time", d.highlight.ramp_time);
            h.field("keep_bounds", d.highlight.keep_bounds);
        });
        x.object("metal", [&](auto& m) {
            m.field("cells", d.metal.cells);
            m.field("density", d.metal.density);
            m.field("gravity", d.metal.gravity);
            m.field("tip_load", d.metal.tip_load);
            m.field("yield_strength", d.metal.yield_strength);
            m.field("reference_temperature", d.metal.reference_temperature);
            m.field("softening_temperature", d.metal.softening_temperature);
            m.field("min_yield_fraction", d.metal.min_yield_fraction);
            m.field("plastic_rate", d.metal.plastic_rate);
            m.field("max_angle", d.metal.max_angle);
            m.field("meters_per_unit", d.metal.meters_per_unit);
            m.field("anchor", d.metal.anchor);
            m.field("both_ends", d.metal.both_ends);
        });
    });
    auto& b = s.burn;
    io.object("burn", [&](auto& x) {
        x.field("ambient_temperature", b.ambient_temperature);
        x.field("initial_fuel", b.initial_fuel);
        x.field("fuel_noise", b.fuel_noise);
        x.field("diffusivity", b.diffusivity);
        x.field("cooling_rate", b.cooling_rate);
        x.field("ignition_temperature", b.ignition_temperature);
        x.field("pre_exponential", b.pre_exponential);
        x.field("activation_energy", b.activation_energy);
        x.field("gas_constant", b.gas_constant);
        x.field("char_fuel", b.char_fuel);
        x.field("combustion_heat", b.combustion_heat);
        x.field("flame_temperature", b.flame_temperature);
        x.field("flame_heat_transfer", b.flame_heat_transfer);
        x.field("plume_strength", b.plume_strength);
        x.field("plume_reference_rate", b.plume_reference_rate);
        x.field("plume_radius", b.plume_radius);
        x.field("plume_spread", b.plume_spread);
        x.field("plume_rise", b.plume_rise);
        x.field("plume_drop", b.plume_drop);
        x.field("emitter_cell", b.emitter_cell);
        x.field("reaction_step", b.reaction_step);
        x.field("stability", b.stability);
        x.field("max_substeps", b.max_substeps);
        x.field("diffusion_iterations", b.diffusion_iterations);
        x.field("char_oxidation_speed", b.char_oxidation_speed);
        x.field("threads", b.threads);
        x.field("heating_only", b.heating_only);
    });
    io.object("ignition", [&](auto& x) {
        x.field("auto", s.ignition.auto_point);
        x.field("point", s.ignition.ignition.point);
        x.field("radius", s.ignition.ignition.radius);
        x.field("temperature", s.ignition.ignition.temperature);
        x.field("duration", s.ignition.ignition.duration);
        x.field("heat_transfer", s.ignition.ignition.heat_transfer);
        x.field("path_end", s.ignition.ignition.path_end);
        x.field("travel_time", s.ignition.ignition.travel_time);
    });
    io.object("camera", [&](auto& x) {
        x.field("azimuth_deg", s.camera.azimuth_deg);
        x.field("elevation_deg", s.camera.elevation_deg);
        x.field("fov_deg", s.camera.fov_deg);
        x.field("margin", s.camera.margin);
        x.field("target_offset", s.camera.target_offset);
    });
    auto& r = s.run;
    io.object("run", [&](auto& x) {
        x.field("frames", r.frames);
        x.field("dt", r.dt);
        x.field("substeps", r.substeps);
        x.field("width", r.width);
        x.field("height", r.height);
        x.field("seed", r.seed);
        x.field("backend", r.backend);
        x.field("verify", r.verify);
        x.field("verify_tolerance", r.verify_tolerance);
        x.field("export_meshes", r.export_meshes);
        x.field("render", r.render);
        x.field("out", r.out);
        x.field("contact_columns", r.contact_columns);
        x.field("contact_frames", r.contact_frames);
    });
    io.field("field", s.field);
}

}  // namespace

json scene_to_json(const Scene& s) {
    json j;
    Writer w(j);
    describe_scene(w, s);
    return j;
}

Scene scene_from_json(const json& j) {
    Scene s;
    {
        Reader top(j, "");
        // A file starts from the built-in scene of its model.
        Model model = Model::match;
        top.field("model", model);
        s = builtin_scene(enum_name(model));  // every named model has a built-in scene
        describe_scene(top, s);
    }
    validate_scene(s);
    return s;
}

Scene load_scene_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error("cannot open scene file '" + path + "'");
    std::stringstream ss;
    ss << in.rdbuf();
    json j;
    try {
        j = json::parse(ss.str());
    } catch (const json::exception& e) {
        // parse_error, and out_of_range for a number beyond double (1e999: JSON has no Inf/NaN).
        throw Error("scene file '" + path + "' is not valid JSON: " + e.what());
    }
    try {
        return scene_from_json(j);
    } catch (const Error& e) {
        throw Error(path + ": " + e.what());
    }
}

void validate_scene(const Scene& s) {
    auto fail = [](const std::string& what) { throw Error("scene: " + what); };
    const RunSettings& r = s.run;
    if (r.frames < 1 || r.frames > 100000) fail("run.frames must be in 1..100000");
    if (!(r.dt > 0.0f) || !std::isfinite(r.dt) || r.dt > 60.0f) fail("run.dt must be in (0, 60] s");
    if (r.substeps < 1 || r.substeps > 1000) fail("run.substeps must be in 1..1000");
    if (r.width < 16 || r.width > 8192 || r.height < 16 || r.height > 8192)
        fail("run.width and run.height must be in 16..8192");
    if (r.backend != "vulkan" && r.backend != "cpu") fail("run.backend must be vulkan or cpu");
    if (!(r.verify_tolerance > 0.0f) || !std::isfinite(r.verify_tolerance))
        fail("run.verify_tolerance must be > 0");
    if (r.out.empty()) fail("run.out must not be empty");
    if (r.contact_columns < 1 || r.contact_columns > 64) fail("run.contact_columns must be in 1..64");
    if (r.contact_frames < 1 || r.contact_frames > 1024) fail("run.contact_frames must be in 1..1024");
    if (s.mesh.file.empty() && (s.mesh.target_vertices < 16 || s.mesh.target_vertices > 4000000))
        fail("mesh.target_vertices must be in 16..4000000");
    const CameraSettings& c = s.camera;
    for (float v : {c.azimuth_deg, c.elevation_deg, c.fov_deg, c.margin, c.target_offset.x,
                    c.target_offset.y, c.target_offset.z})
        if (!std::isfinite(v)) fail("camera values must be finite");
    if (c.fov_deg < 1.0f || c.fov_deg > 170.0f) fail("camera.fov_deg must be in 1..170");
    if (c.margin < 0.1f || c.margin > 100.0f) fail("camera.margin must be in 0.1..100");
    if (c.elevation_deg < -89.0f || c.elevation_deg > 89.0f)
        fail("camera.elevation_deg must be in -89..89");
    DeformerSettings d = s.deformer;
    d.model = s.model;
    validate_settings(d);
    burn::validate_burn_params(s.burn);
    burn::validate_ignition(s.ignition.ignition);
    // Combinations: steel heats but does not burn, and a torch is a world point.
    if (s.model == Model::metal && !s.burn.heating_only)
        fail("model metal needs burn.heating_only true (a metal bar heats under the torch; it has no fuel to burn)");
    if (s.burn.heating_only && s.ignition.auto_point)
        fail("ignition.auto must be false with burn.heating_only: the torch is the world point ignition.point "
             "(not snapped onto the surface), so auto would be ignored");
}

}  // namespace simffd::app
