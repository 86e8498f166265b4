// Trial mode's statistics (paper §6.3–6.5): the schedule, the trial CSV and the summary.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "teleaid/trials/trials.hpp"

namespace teleaid {
namespace {

// `n` values whose mean is exactly `mean` and whose sample deviation is exactly `s`.
std::vector<double> sample_with(double mean, double s, int n) {
    std::vector<double> v;
    const double d = s * std::sqrt(static_cast<double>(n - 1) / n);
    for (int i = 0; i < n; ++i) v.push_back(mean + (i % 2 == 0 ? d : -d));
    if (n % 2 == 1) {  // an odd count: the last value at the mean, the others spread wider
        for (int i = 0; i < n - 1; ++i) v[static_cast<std::size_t>(i)] = mean + (i % 2 == 0 ? s : -s);
        v.back() = mean;
    }
    return v;
}

std::vector<TrialResult> trials_of(int subject, bool aid, const std::vector<double>& times,
                                   const std::vector<double>& pos, const std::vector<double>& ang) {
    std::vector<TrialResult> out;
    for (std::size_t i = 0; i < times.size(); ++i)
        out.push_back(
            TrialResult{subject, static_cast<int>(i) + 1, static_cast<int>(i % 8) + 1, aid, times[i], pos[i], ang[i]});
    return out;
}

const TrialSummary& row(const std::vector<TrialSummary>& rows, int subject, bool aid, TrialMeasure m) {
    for (const TrialSummary& s : rows)
        if (s.subject == subject && s.aid == aid && s.measure == m) return s;
    ADD_FAILURE() << "no row for subject " << subject;
    return rows.front();
}

TEST(TrialStats, TQuantilesMatchTheTables) {
    EXPECT_NEAR(student_t_quantile(0.995, 7), 3.499, 5e-4) << "the paper's t for n = 8";
    EXPECT_NEAR(student_t_quantile(0.995, 1), 63.657, 1e-3);
    EXPECT_NEAR(student_t_quantile(0.995, 4), 4.604, 1e-3);
    EXPECT_NEAR(student_t_quantile(0.995, 30), 2.750, 1e-3);
    EXPECT_NEAR(student_t_quantile(0.975, 10), 2.228, 1e-3);
}

// Table 6.5-1, subject 1: with the aid, task time x̄ 47.1 s, s 13.4 s, n 8 → 99% range 30.5…63.6.
TEST(TrialStats, ReproducesThePapersRangesForSubjectOne) {
    std::vector<TrialResult> r =
        trials_of(1, true, sample_with(47.1, 13.4, 8), sample_with(0.20, 0.08, 8), sample_with(0.34, 0.24, 8));
    const auto without =
        trials_of(1, false, sample_with(86.1, 31.4, 8), sample_with(0.68, 0.28, 8), sample_with(1.80, 0.74, 8));
    r.insert(r.end(), without.begin(), without.end());
    const auto summary = summarise_trials(r);
    ASSERT_TRUE(summary.ok()) << summary.message();
    ASSERT_EQ(summary->size(), 6u);
    const TrialSummary& t = row(*summary, 1, true, TrialMeasure::kTimeS);
    EXPECT_EQ(t.n, 8);
    EXPECT_NEAR(t.mean, 47.1, 1e-9);
    EXPECT_NEAR(t.s, 13.4, 1e-9);
    EXPECT_NEAR(t.c, t.t * 13.4 / std::sqrt(8.0), 1e-9);
    EXPECT_NEAR(t.c, 3.499 * 13.4 / std::sqrt(8.0), 5e-3) << "c = 3.499 s/√8 to the table's precision";
    EXPECT_NEAR(t.high, 63.6, 0.1);
    EXPECT_NEAR(t.low, 30.5, 0.1);
    const TrialSummary& tw = row(*summary, 1, false, TrialMeasure::kTimeS);
    EXPECT_NEAR(tw.high, 124.9, 0.1);
    EXPECT_NEAR(tw.low, 47.2, 0.1);
    // The paper: task time ranges overlap (no conclusion); position and angle errors do not.
    EXPECT_FALSE(t.significant);
    EXPECT_FALSE(tw.significant);
    EXPECT_TRUE(row(*summary, 1, true, TrialMeasure::kPositionErrorCm).significant);
    EXPECT_TRUE(row(*summary, 1, false, TrialMeasure::kOrientationErrorDeg).significant);
    const TrialSummary& pos = row(*summary, 1, false, TrialMeasure::kPositionErrorCm);
    EXPECT_NEAR(pos.high, 1.03, 0.01);
    EXPECT_NEAR(pos.low, 0.33, 0.01);
    // Welch's test agrees and is less conservative than the overlap rule.
    EXPECT_LT(row(*summary, 1, true, TrialMeasure::kPositionErrorCm).welch_p, 0.01);
    EXPECT_LT(t.welch_p, 0.05);
    EXPECT_GT(t.welch_p, 0.001);
}

TEST(TrialStats, OtherSampleSizesUseTheirOwnDegreesOfFreedom) {
    std::vector<TrialResult> r =
        trials_of(3, true, sample_with(10, 2, 5), sample_with(1, 0.1, 5), sample_with(2, 0.5, 5));
    const auto b = trials_of(3, false, sample_with(12, 3, 3), sample_with(1.5, 0.2, 3), sample_with(3, 1, 3));
    r.insert(r.end(), b.begin(), b.end());
    const auto summary = summarise_trials(r);
    ASSERT_TRUE(summary.ok()) << summary.message();
    const TrialSummary& a5 = row(*summary, 3, true, TrialMeasure::kTimeS);
    EXPECT_EQ(a5.n, 5);
    EXPECT_NEAR(a5.mean, 10.0, 1e-9);
    EXPECT_NEAR(a5.s, 2.0, 1e-9);
    EXPECT_NEAR(a5.t, 4.604, 1e-3);
    EXPECT_NEAR(a5.c, a5.t * 2.0 / std::sqrt(5.0), 1e-9);
    const TrialSummary& b3 = row(*summary, 3, false, TrialMeasure::kTimeS);
    EXPECT_EQ(b3.n, 3);
    EXPECT_NEAR(b3.t, 9.925, 1e-3);
    EXPECT_NEAR(b3.low, 12.0 - 9.925 * 3.0 / std::sqrt(3.0), 1e-2);
}

TEST(TrialStats, WelchPValueOfAKnownCase) {
    // Means 0 and 1, s = 1, n = 10 each: t = −2.236 with 18 degrees of freedom, p = 0.0381.
    EXPECT_NEAR(welch_p_value(0, 1, 10, 1, 1, 10), 0.0381, 2e-4);
    EXPECT_NEAR(welch_p_value(5, 1, 10, 5, 2, 10), 1.0, 1e-12);
}

TEST(TrialStats, FewerThanTwoTrialsInAConditionIsAnError) {
    std::vector<TrialResult> r = trials_of(2, true, {10, 11, 12}, {1, 1, 1}, {1, 1, 1});
    r.push_back(TrialResult{2, 4, 1, false, 9, 1, 1});
    const auto summary = summarise_trials(r);
    ASSERT_FALSE(summary.ok());
    EXPECT_NE(summary.message().find("subject 2, without the aid: 1 trial(s)"), std::string::npos) << summary.message();
}

TEST(TrialCsv, RoundTripsAndAcceptsColumnsInAnyOrderWithExtras) {
    const TrialResult a{1, 1, 6, true, 47.25, 0.2, 0.34};
    const TrialResult b{1, 2, 4, false, 80.5, 0.75, 1.5};
    const std::string text =
        std::string(kTrialCsvHeader) + ",note\n" + trial_csv_line(a) + ",x\n" + trial_csv_line(b) + "\n";
    const auto parsed = parse_trial_csv(text, "t.csv");
    ASSERT_TRUE(parsed.ok()) << parsed.message();
    ASSERT_EQ(parsed->size(), 2u);
    EXPECT_EQ((*parsed)[0].start_location, 6);
    EXPECT_TRUE((*parsed)[0].aid);
    EXPECT_FALSE((*parsed)[1].aid);
    EXPECT_EQ((*parsed)[1].time_s, 80.5);
    EXPECT_EQ((*parsed)[1].orientation_error_deg, 1.5);
    const auto reordered = parse_trial_csv(
        "aid,time_s,subject,trial,start_location,orientation_error_deg,position_error_cm\r\nno,3.5,2,1,7,0.5,0.25\r\n",
        "r.csv");
    ASSERT_TRUE(reordered.ok()) << reordered.message();
    EXPECT_EQ((*reordered)[0].subject, 2);
    EXPECT_EQ((*reordered)[0].position_error_cm, 0.25);
}

TEST(TrialCsv, BadInputNamesTheFileLineAndColumn) {
    const std::string h = std::string(kTrialCsvHeader) + "\n";
    struct Case {
        std::string text, expect;
    };
    const std::vector<Case> cases = {
        {"subject,trial,aid,time_s,position_error_cm,orientation_error_deg\n",
         "t.csv:1: header: no column 'start_location'"},
        {h + "1,1,1,yes,10,0.1,0.2\n1,2,3,maybe,10,0.1,0.2\n", "t.csv:3: aid: not yes or no: 'maybe'"},
        {h + "1,1,1,yes,ten,0.1,0.2\n", "t.csv:2: time_s: not a number ≥ 0: 'ten'"},
        {h + "1,1,1,yes,10,0.1\n", "t.csv:2: orientation_error_deg: missing"},
        {h + "0,1,1,yes,10,0.1,0.2\n", "t.csv:2: subject: not a whole number ≥ 1: '0'"},
        {h + "1,1,1,yes,nan,0.1,0.2\n", "t.csv:2: time_s"},
        {"", "t.csv: empty"},
    };
    for (const Case& c : cases) {
        const auto r = parse_trial_csv(c.text, "t.csv");
        ASSERT_FALSE(r.ok()) << c.text;
        EXPECT_NE(r.message().find(c.expect), std::string::npos) << r.message() << "\nwanted: " << c.expect;
    }
}

TEST(TrialSchedule, EveryLocationOnceWithAndOnceWithoutTheAidInAShuffledOrder) {
    const auto schedule = make_trial_schedule(3, 8, 42);
    ASSERT_EQ(schedule.size(), 48u);
    std::map<int, std::multiset<std::pair<int, bool>>> seen;
    std::map<int, std::vector<int>> order;
    for (const ScheduledTrial& t : schedule) {
        seen[t.subject].insert({t.start_location, t.aid});
        order[t.subject].push_back(t.trial);
    }
    for (int subject = 1; subject <= 3; ++subject) {
        for (int loc = 1; loc <= 8; ++loc) {
            EXPECT_EQ(seen[subject].count({loc, true}), 1u) << "subject " << subject << " location " << loc;
            EXPECT_EQ(seen[subject].count({loc, false}), 1u) << "subject " << subject << " location " << loc;
        }
        for (int i = 0; i < 16; ++i) EXPECT_EQ(order[subject][static_cast<std::size_t>(i)], i + 1);
    }
    auto sequence = [](const std::vector<ScheduledTrial>& s, int subject) {
        std::vector<std::pair<int, bool>> v;
        for (const ScheduledTrial& t : s)
            if (t.subject == subject) v.push_back({t.start_location, t.aid});
        return v;
    };
    EXPECT_NE(sequence(schedule, 1), sequence(schedule, 2)) << "each subject has an order of its own";
    EXPECT_EQ(sequence(make_trial_schedule(3, 8, 42), 2), sequence(schedule, 2)) << "the seed fixes the schedule";
    EXPECT_NE(sequence(make_trial_schedule(3, 8, 43), 1), sequence(schedule, 1));
}

TEST(TrialSchedule, TomlRoundTripAndErrorsNameTheLine) {
    const auto schedule = make_trial_schedule(2, 8, 7);
    const auto back = read_trial_schedule(trial_schedule_toml(schedule, 7), "s.toml");
    ASSERT_TRUE(back.ok()) << back.message();
    ASSERT_EQ(back->size(), schedule.size());
    for (std::size_t i = 0; i < schedule.size(); ++i) {
        EXPECT_EQ((*back)[i].subject, schedule[i].subject);
        EXPECT_EQ((*back)[i].trial, schedule[i].trial);
        EXPECT_EQ((*back)[i].start_location, schedule[i].start_location);
        EXPECT_EQ((*back)[i].aid, schedule[i].aid);
    }
    const auto bad =
        read_trial_schedule("[[trial]]\nsubject = 1\ntrial = 1\nstart_location = 2\naid = \"yes\"\n", "s.toml");
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.message().find("s.toml:5: aid"), std::string::npos) << bad.message();
    const auto unknown =
        read_trial_schedule("[[trial]]\nsubject = 1\ntrial = 1\nstart_location = 2\nspeed = 3\n", "s.toml");
    ASSERT_FALSE(unknown.ok());
    EXPECT_NE(unknown.message().find("s.toml:5: trial: unknown key 'speed'"), std::string::npos) << unknown.message();
    const auto missing = read_trial_schedule("[[trial]]\nsubject = 1\naid = true\n", "s.toml");
    ASSERT_FALSE(missing.ok());
    EXPECT_NE(missing.message().find("trial missing"), std::string::npos) << missing.message();
}

}  // namespace
}  // namespace teleaid
