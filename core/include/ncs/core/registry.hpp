// Kinds (plant models, detectors, attacks, transports) register under their name; looking
// up an unknown name lists the known ones and suggests the nearest.
#pragma once

#include <algorithm>
#include <cstddef>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace ncs {

/// Bad scenario input: the message starts with "FILE:LINE: key.path: ".
class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Levenshtein distance: insertions, deletions and substitutions each cost 1.
std::size_t edit_distance(std::string_view a, std::string_view b);

/// The candidate nearest to `name` by edit distance, or "" when none is close enough to
/// be a typo (more than max(2, |name|/3) edits away). Ties go to the first listed.
std::string nearest_name(std::string_view name, const std::vector<std::string>& candidates);

/// "'cartpole' is not one of: cart_pole, dc_motor (did you mean 'cart_pole'?)": the
/// wording the scenario reader uses for every closed set of choices.
std::string unknown_name_message(std::string_view name, const std::vector<std::string>& known);

/// Names → entries (a factory, an option reader, a description: whatever the kind needs).
/// Entries are added once, typically from a static initialiser in the kind's own file.
template <class Entry>
class Registry {
 public:
  /// How names() lists the kinds: sorted (independent of link order, for kinds that
  /// register from static initialisers) or in the order they were added.
  enum class Order { kSorted, kAdded };

  explicit Registry(std::string what, Order order = Order::kSorted)
      : what_(std::move(what)), order_(order) {}

  /// Adds a kind. A second kind under the same name is a programming error (two files
  /// claiming one name), reported at start-up rather than resolved silently.
  bool add(std::string name, Entry entry) {
    if (name.empty()) throw std::logic_error("a " + what_ + " needs a name");
    if (entries_.count(name)) throw std::logic_error(what_ + " '" + name + "' registered twice");
    added_.push_back(name);
    entries_.emplace(std::move(name), std::move(entry));
    return true;
  }

  const Entry* find(std::string_view name) const {
    const auto it = entries_.find(name);
    return it == entries_.end() ? nullptr : &it->second;
  }

  /// The entry; std::invalid_argument naming the kind, the known ones and the nearest.
  const Entry& at(std::string_view name) const {
    if (const Entry* e = find(name)) return *e;
    throw std::invalid_argument("unknown " + what_ + ": " + unknown_name_message(name, names()));
  }

  bool contains(std::string_view name) const { return find(name) != nullptr; }
  bool empty() const { return entries_.empty(); }
  std::size_t size() const { return entries_.size(); }
  /// What the registry holds ("plant model"), for messages.
  const std::string& what() const { return what_; }

  std::vector<std::string> names() const {
    if (order_ == Order::kAdded) return added_;
    std::vector<std::string> out;
    out.reserve(entries_.size());
    for (const auto& [name, entry] : entries_) out.push_back(name);
    return out;
  }

 private:
  std::string what_;
  Order order_;
  std::map<std::string, Entry, std::less<>> entries_;
  std::vector<std::string> added_;
};

}  // namespace ncs
