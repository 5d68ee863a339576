#pragma once
// Progress of a long run: on a terminal, one line rewritten in place (what, how far, rate, time
// left) at most four times a second; in a log (stderr not a terminal) nothing until done.

#include <chrono>
#include <string>
#include <utility>
#include <vector>

namespace granflow {

class Progress {
  public:
    // `what`: e.g. "particles"; `total`: the end value of the progress variable (e.g. tau_end).
    Progress(std::string what, std::string variable, double start, double total,
             bool enabled = true);
    ~Progress();
    // `rate` is printed as given (e.g. "1.52 M coll/s").
    void update(double value, const std::string& rate);
    void finish();
    static bool terminal();

    // Seconds left to reach `total` from `value`, at the rate of the last `window` seconds of
    // (elapsed seconds, value) samples, or of the whole run while it is shorter: a run whose
    // rate falls (a continuum entering the clustered state takes ten times more steps per tau)
    // is not promised its early speed. NaN before the value has moved.
    static double time_left(const std::vector<std::pair<double, double>>& samples, double total,
                            double window);

  private:
    std::string what_, variable_;
    double start_, total_;
    bool enabled_, open_ = false;
    std::chrono::steady_clock::time_point begin_, last_;
    std::vector<std::pair<double, double>> samples_; // (elapsed s, value), one per update shown
};

} // namespace granflow
