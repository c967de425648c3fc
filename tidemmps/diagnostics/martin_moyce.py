"""Martin & Moyce (1952), the collapse of a 2-D liquid column with height/width n² = 2: the published numbers.

J. C. Martin and W. J. Moyce (1952), "An experimental study of the collapse of liquid columns on a rigid horizontal
plane", Phil. Trans. R. Soc. Lond. A 244, 312-324: Table 2 (surge front) and Table 6 (residual column height), the
column a = 2.25 in wide and 2a high. The same numbers are in ``tests/data/martin_moyce_1952_n2_2_*_table.csv``
(``tests/unit/test_validate.py`` checks that they agree); they ship here so that ``tidemmps validate`` works
from an installed package.

Front: Z = x/a at T = t √(2g/a) (the time each 0.5-in mark was passed). Height: h/(2a) at τ = t √(g/a) (the time
the column at the back wall passed each 0.25-in mark; no factor n in τ).
"""

import numpy as np

HEIGHT_OVER_WIDTH = 2.0  # n² of the tables

# (T, Z): Table 2, n² = 2.
FRONT = np.array([
    (0.41, 1.11), (0.84, 1.22), (1.19, 1.44), (1.43, 1.67), (1.63, 1.89), (1.83, 2.11), (1.98, 2.33), (2.20, 2.56),
    (2.32, 2.78), (2.51, 3.00), (2.65, 3.22), (2.83, 3.44), (2.98, 3.67), (3.11, 3.89), (3.33, 4.11),
])

# (τ, h/2a): Table 6, n² = 2.
HEIGHT = np.array([
    (0.56, 0.94), (0.77, 0.89), (0.93, 0.83), (1.08, 0.78), (1.28, 0.72), (1.46, 0.67), (1.66, 0.61), (1.84, 0.56),
    (2.00, 0.50), (2.21, 0.44), (2.45, 0.39), (2.70, 0.33), (3.06, 0.28), (3.44, 0.22), (4.20, 0.17), (5.25, 0.11),
    (7.40, 0.06),
])
