// The seed's confidence rule over a detection's candidate types: a confident detection registers
// its type only; a doubtful one the top n types, keeping the best that passes. Every outcome
// carries a status and a reason.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "engine/acceptance.hpp"

namespace jishou {

struct Candidate {
  std::string code;        // library code of the type
  double confidence = 0;   // detector confidence in [0, 1]
  std::string type;        // the detected type the code stands for (a class label with several
                           // template variants); empty: the code is its own type
};

struct ConfidenceRuleSettings {
  double threshold = 0.5;  // confidence ≥ threshold → register that type only
  int top_n = 3;           // below it → register the top n types, keep the best that passes
};

struct RuleOutcome {
  FitStatus status = FitStatus::failed;  // accepted when a type was kept
  std::string code;                      // the type kept (empty when skipped)
  std::size_t fit_index = 0;             // which of `tried` was kept
  std::vector<std::string> tried;        // codes registered, in order
  std::string reason;                    // why kept / why skipped
};

// Applies the rule: `fit(code)` registers one code and returns its verdict and score. Types
// ranked by their best confidence (ties by code). High confidence → that type (every code of it);
// low → the top n types (every code of them); keep the passing code with the lowest score; no
// candidate or none passing → skipped with the reason.
struct TypeFit {
  Verdict verdict;
  double score = 0;  // lower is better, comparable across the codes fitted to one crop (the run: 1 − coverage)
};
RuleOutcome apply_confidence_rule(std::vector<Candidate> candidates, const ConfidenceRuleSettings& settings,
                                  const std::function<TypeFit(const std::string& code)>& fit);

}  // namespace jishou
