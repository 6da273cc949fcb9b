# Explanations merged into docs/paper-comparison.md by `cosim compare --notes`.
# Key = the statement's key (see cosim/paper_comparison.py); text = why we agree or not
# and which run shows it. The numbers are in the generated tables; the notes point at
# the table or check that carries them and describe what it shows (they were written
# against the results listed under Sources; re-read them when the model changes).
preamble: |
  **How to read this.** Our numbers come from this project's co-simulation: the
  hydropneumatic FMU coupled to the PyBullet chassis with the `band` track, run with
  the shipped scenarios' master settings (listed under Sources, "settings"; the EF
  window starts at 1 s and runs to the end of the 20 s traverse). They are set against
  the paper's AMESim + MBD results by the criterion in the last column. Every sweep
  and check was run on the same committed code (see Sources).

  **Why we mostly disagree.**
  1. *Our EF is several times the paper's everywhere* (about 80 to 670 in the three
     sweeps against 11-21), also at d = 1.5 mm where no end stop is reached. Not a
     co-simulation artefact: macro steps from 1 ms down to 0.25 ms move it by at most
     about 10 % (check "d = 1.5 mm at smaller macro steps"; its 0.5 ms row is the
     diameter sweep's own setting and reproduces its number exactly). Part is the
     metric: our window includes flat road before and after the barrier, and our
     signals are sampled every millisecond (table "How much the
     metric's definition moves EF": over the traverse only, and on 10 ms means, EF
     drops by up to 60 %). The rest is our contact dynamics: the band track and the
     penalty wheel-road contacts give sharper bounce and pitch accelerations than the
     paper's MBD model, so the crest factors max/rms are larger. The paper does not
     state its window or output rate.
  2. *At the nominal L = 85 mm our wheels reach the bottom stop* (negative breakdown)
     when they roll off the barrier, for every pipe of 3 mm and wider (breakdowns
     column of the sweeps); the paper reports none there. On the step these impacts
     dominate EF and make it rise with d. With the stroke doubled (check "diameter with
     the stroke doubled") the stops are never reached and EF no longer rises with d on
     either barrier: what d changes there is mainly whether and how hard the wheels hit
     the stop, not the ride between impacts. Why the narrow pipes do not make the ride
     worse either is point 3.
  3. *The paper's steep fall of EF from 1.5 to 6 mm does not appear, because our oil
     chambers cavitate.* The gas spring is inside each cylinder; the pipe only carries
     the annulus oil to and from the tank, which in road mode is at atmospheric
     pressure. On compression the annulus draws oil in through its pipe. A narrow pipe
     cannot pass it, the chamber falls to the cavitation pressure (domain-notes
     section 2: the paper's model lets it fall below zero absolute, ours clamps it), and
     the oil can then resist compression with no more than (p_tank - p_cav) A2, whatever
     d. Table "What the pipe does in the cylinders" shows it: the narrower the pipe, the
     longer the chambers sit at the cavitation pressure (about half the run at 1.5 mm),
     the oil force against compression is that cap for every pipe up to 9 mm, and only
     against extension does it grow as d shrinks. So a narrow pipe here is a rebound
     damper with free compression (and free travel back while the cavity closes); the
     oil takes no more energy out at 1.5 mm than at 3 mm, and the gas spring meets the
     bumps as it does with a wide pipe. In the paper's model, which lets the pressure
     go below zero, the 1.5 mm pipe can resist both strokes. Check "diameter with
     suction headroom before cavitation" gives the chambers that headroom (tank at 1.1
     and 3.1 MPa, gas pre-charge raised to keep the static force; the spring is then
     stiffer and the bottom stops are reached less or not at all, which lowers EF at 6
     and 12 mm): the oil then resists compression up to the new cap, its energy in
     compression grows several-fold at 1.5 and 3 mm, and EF at 1.5 and 3 mm lies
     clearly above EF at 4.5 to 12 mm on the step at both pressures and on the
     trapezoid at 3.1 MPa: the paper's fall to ~6 mm. It is not the paper's shape in
     detail: the highest EF is at 3 mm (whose chambers hardly cavitate
     any more, while at 1.5 mm they still do for part of the run), and at 1.1 MPa the
     trapezoid shows no fall.
d_trend_trapezoid: |
  EF at 1.5 mm is about a quarter above the minimum (at 3 mm), far from the paper's
  steep fall; from 3 to 12 mm the curve moves up and down with no trend (its highest
  point, at 9 mm, has the sweep's largest bounce acceleration). The bottom-stop
  episodes (one at 3 mm, four from 4.5 mm on) are not the reason: with the stroke
  doubled (no stops) EF at 1.5 mm is below that at 3 and 6 mm. The reason is the
  cavitating oil chamber (preamble point 3): the 1.5 mm pipe resists compression no
  more than a wide one. With suction headroom (check "diameter with suction headroom
  before cavitation", tank at 3.1 MPa) EF at 1.5 and 3 mm lies clearly above EF at
  4.5 to 12 mm; at 1.1 MPa the trapezoid's curve stays flat.
d_trend_step: |
  Reversed: EF is lowest at 1.5 mm, the only diameter without bottom-stop breakdowns
  when the wheels drop off the 200 mm step, and rises with d up to 9 mm as the impacts
  get harder. Without the stops (check "diameter with the stroke doubled") the step's
  EF no longer rises with d, but EF at 1.5 mm is only a little above that at 6 and
  12 mm: the narrow pipes' chambers cavitate and do not resist compression (preamble
  point 3). With suction headroom (check "diameter with suction headroom before
  cavitation", tank at 1.1 and 3.1 MPa) EF at 1.5 and 3 mm lies clearly above EF at
  4.5 to 12 mm, the paper's fall, with its highest value at 3 mm rather than 1.5 mm.
d_rise_trapezoid: |
  Agrees by the criterion, but only because EF(12 mm) happens to lie close to the
  minimum at 3 mm; between them the curve moves up and down (highest at 9 mm). The
  pipe's damping does fall with d (oil force against extension, table "What the pipe
  does in the cylinders"), but that is not what shapes our curve.
d_rise_step: |
  Our rise beyond the minimum (at 1.5 mm) is the bottom-stop impacts growing with d up
  to 9 mm (a wider pipe damps the extension less), not a slight damping effect.
d15_trapezoid: |
  Several times the paper's 21.25. Not the macro step (check "d = 1.5 mm at smaller
  macro steps": 1, 0.5 and 0.25 ms). Window and output rate account for part (table
  "How much the metric's definition moves EF"); the rest is our sharper contact
  accelerations.
d15_step: |
  Far above the paper's 11.34, nearly unchanged from 1 to 0.25 ms macro step (check
  "d = 1.5 mm at smaller macro steps"). Over the traverse only, the step's EF at
  1.5 mm falls by about half (table "How much the metric's definition moves EF").
d6_d12_trapezoid: |
  Agrees.
d6_d12_step: |
  Both hit the bottom stops several times; the difference between them is the
  difference in those impacts. Without stops (stroke doubled) they differ little.
flow_trapezoid: |
  Agrees: the 1.5 mm pipe throttles the oil flow to a small fraction of the 6 and
  12 mm flows (Fig. 13 analogue below). Where it cannot supply the compression stroke
  the chamber cavitates instead (table "What the pipe does in the cylinders"), so the
  low flow does not stiffen the suspension in compression (preamble point 3).
flow_step: |
  Agrees, as on the trapezoid.
length_trapezoid: |
  EF does not grow steadily with l: its largest value is at 0.1 m, where the short
  pipe damps the wheels' extension least (the largest peak bounce acceleration of the
  sweep); from 0.5 to 2 m it grows, as the paper says, but by far more than 1 because
  our EF is several times larger (a change "below 1" on an EF of 11-21 is a few
  percent; ours is a few percent per 0.5 m from 0.5 m on, more from 1.5 to 2 m).
length_step: |
  Agrees by the criterion at the end points, but the curve in between moves by tens:
  on the step every run hits the bottom stops and the impacts, not the pipe loss,
  set EF.
L_optimum_trapezoid: |
  Our minimum sits lower (around 60 mm). The extension room is 155 mm - L: from
  about L = 80 mm the wheels reach the bottom stop when they roll off the barrier,
  below about 50 mm they reach the top stop (breakdowns in the chamber sweep); between
  the two there are none and EF is lowest. The paper's optimum at 80-85 mm implies its
  wheels droop less after the barrier, which a chain track carrying them would do; our
  chain check (check "band vs chain track") still shows bottom stops at 85 and 110 mm.
L_optimum_step: |
  Agrees by the criterion: the minimum lies at 70 mm, the lowest value the criterion
  accepts, below the paper's 80-85 mm. Its bottom-stop episodes there are short (a
  few tenths of a second in all); from 80 mm on they last seconds (breakdowns in the
  chamber sweep's results).
L_fall_trapezoid: |
  EF falls from 50 to 60 mm as the paper says, then rises again where the bottom-stop
  episodes begin (see the optimum note).
L_fall_step: |
  As on the trapezoid: down from 50 to 70 mm, up at 80 mm as the bottom-stop episodes
  lengthen.
L_sides_trapezoid: |
  Top-stop breakdowns appear at 50 mm and below (as the paper's Test 1) and bottom-stop
  ones from 80 mm on, but on the trapezoid they raise EF only moderately; 85 mm is not
  our minimum, so the rise "above 85 mm" is measured from a higher point.
L_sides_step: |
  The step's EF rises steeply above 85 mm (bottom stops at more wheels); below 50 mm it
  stays high but no longer rises, the top stops at the first and last wheels setting
  in from 50 mm already.
breakdown_40: |
  Agrees: at L = 40 mm the trapezoid drives cylinders 3, 4 and 5 to the top stop in
  turn as the hull tips over the barrier, the 4th among them. The largest bounce
  acceleration coincides with the 5th cylinder's top stop, at a time within a few
  hundredths of a second of the paper's 12.21 s.
peak_acc_40: |
  The time agrees closely (see breakdown_40); the magnitude is about 2.5 times the
  paper's 4 m/s2: our top-stop contact (stiff, damped: 2e7 N/m, 2e4 N s/m, stated
  choices in fmus/params.py) and the band track's contacts are harsher than the
  paper's, and the paper reads its value off a plotted curve.
breakdown_110: |
  We get negative breakdowns at L = 110 mm, but at cylinders 2 to 5 as each wheel rolls
  off the barrier, not at the 5th and 6th "where the track goes slack". The band track
  cannot go slack (its tension is a force along the band); the chain track can, but
  in our chain check (check "band vs chain track") the bottom stops still come at
  cylinders 2 to 5: with 45 mm of extension room every wheel that drops off the
  barrier reaches its stop, slack or not.
step_smoother: |
  In our model the step is rougher than the trapezoid in every case: dropping off its
  200 mm, nearly vertical face sends the wheels to their bottom stops for every pipe
  of 3 mm and wider (breakdown counts in the diameter sweep) and gives the largest
  bounce accelerations (also at 1.5 mm, without stops), while the
  trapezoid's ramps let the wheels follow the profile. The paper's step is the
  smoother, consistent with its wheels not reaching their stops.
