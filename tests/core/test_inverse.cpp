// The rest ↔ world maps of docs/design.md §8: round trips on bent matches and crumpled sheets,
// object-to-world transforms, outside points, thread-count independence.
#include <cstring>
#include <random>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include <simffd/simffd.hpp>

namespace {

using namespace simffd;

// Round-trip tolerance: 1e-5 of the object's largest extent (float rounding through one
// 3×3 inverse and two barycentric combinations, with margin).
float tolerance_for(const Lattice& l) {
    return 1e-5f * std::max({l.extent.x, l.extent.y, l.extent.z});
}

std::vector<glm::vec3> random_inside(const Lattice& l, std::size_t n, unsigned seed) {
    std::mt19937 gen(seed);
    std::uniform_real_distribution<float> u(0.02f, 0.98f);
    std::vector<glm::vec3> out(n);
    for (auto& p : out)
        p = l.frame.origin + u(gen) * l.extent.x * l.frame.x + u(gen) * l.extent.y * l.frame.y +
            u(gen) * l.extent.z * l.frame.z;
    return out;
}

glm::mat4 some_transform() {
    glm::mat4 m = glm::translate(glm::mat4(1.0f), glm::vec3(3.0f, -1.0f, 0.5f));
    return glm::rotate(m, 0.7f, glm::normalize(glm::vec3(1.0f, 2.0f, 0.5f)));
}

struct Case {
    Lattice lattice;
    std::vector<glm::vec3> deformed;
};

Case bent_match() {
    const Mesh mesh = make_matchstick(2000);
    Case c{fit_match_lattice(mesh.view(), 20), {}};
    std::vector<glm::vec2> bend(20, glm::vec2(0.03f, 0.09f));  // ~110° overall, both axes
    match_lattice(c.lattice, bend, Anchor::start, RelaxParams{}.tau, c.deformed);
    return c;
}

Case crumpled_sheet() {
    const Mesh mesh = make_sheet(2000);
    Case c{fit_sheet_lattice(mesh.view(), 16, 12), {}};
    std::vector<glm::vec2> fold(c.lattice.cell_count());
    std::mt19937 gen(7);
    std::uniform_real_distribution<float> u(-0.04f, 0.04f);
    for (auto& f : fold) f.x = u(gen);
    SheetParams params;
    sheet_lattice(c.lattice, fold, params, c.deformed);
    return c;
}

void expect_round_trip(const Case& c, const glm::mat4& to_world) {
    ASSERT_EQ(count_inverted_tets(c.lattice, c.deformed), 0u) << "the test needs a valid lattice";
    const auto rest = random_inside(c.lattice, 5000, 11);
    std::vector<glm::vec3> world(rest.size()), back(rest.size());
    std::vector<std::uint8_t> inside(rest.size());
    map_rest_to_world(c.lattice, c.deformed, to_world, rest, world, 2);
    const InverseMap inverse(c.lattice, c.deformed, to_world);
    inverse.map_batch(world, back, inside, 2);
    const float tol = tolerance_for(c.lattice);
    float worst = 0.0f;
    std::size_t worst_index = 0;
    for (std::size_t i = 0; i < rest.size(); ++i) {
        EXPECT_EQ(inside[i], 1u) << "point " << i << " lies in the lattice but was reported outside";
        const float e = glm::length(back[i] - rest[i]);
        if (e > worst) worst = e, worst_index = i;
    }
    EXPECT_LE(worst, tol) << "worst round trip at point " << worst_index;
}

TEST(InverseMap, RoundTripOnBentMatch) { expect_round_trip(bent_match(), glm::mat4(1.0f)); }
TEST(InverseMap, RoundTripOnCrumpledSheet) { expect_round_trip(crumpled_sheet(), glm::mat4(1.0f)); }
TEST(InverseMap, RoundTripWithObjectToWorld) { expect_round_trip(bent_match(), some_transform()); }

TEST(InverseMap, OutsidePointsAreReportedAndMappedAffinely) {
    // An affinely deformed lattice: the nearest-tet extrapolation is exact for any point.
    const Mesh mesh = make_matchstick(500);
    const Lattice l = fit_match_lattice(mesh.view(), 6);
    const glm::mat3 A(1.1f, 0.1f, 0.0f, -0.05f, 0.9f, 0.02f, 0.0f, 0.03f, 1.05f);
    std::vector<glm::vec3> deformed = l.rest_vertices();
    for (auto& x : deformed) x = A * x + glm::vec3(0.2f, -0.1f, 0.3f);
    const InverseMap inverse(l, deformed);
    const glm::vec3 rest_far = l.frame.origin + 2.0f * l.extent.x * l.frame.x;  // outside
    glm::vec3 back;
    EXPECT_FALSE(inverse.map(A * rest_far + glm::vec3(0.2f, -0.1f, 0.3f), back));
    EXPECT_LT(glm::length(back - rest_far), 1e-4f);
}

TEST(InverseMap, ThreadCountDoesNotChangeResults) {
    const Case c = crumpled_sheet();
    const auto rest = random_inside(c.lattice, 20000, 5);
    std::vector<glm::vec3> world(rest.size()), one(rest.size()), two(rest.size());
    map_rest_to_world(c.lattice, c.deformed, glm::mat4(1.0f), rest, world, 1);
    const InverseMap inverse(c.lattice, c.deformed);
    inverse.map_batch(world, one, {}, 1);
    inverse.map_batch(world, two, {}, 2);
    EXPECT_EQ(0, std::memcmp(one.data(), two.data(), one.size() * sizeof(glm::vec3)));
}

TEST(InverseMap, RejectsMismatchedSizes) {
    const Case c = bent_match();
    EXPECT_THROW(InverseMap(c.lattice, std::span<const glm::vec3>(c.deformed).first(3)), Error);
    const InverseMap inverse(c.lattice, c.deformed);
    std::vector<glm::vec3> a(4), b(3);
    EXPECT_THROW(inverse.map_batch(a, b, {}), Error);
}

}  // namespace
