.. Written by scripts/make_datasheet_page.py with docs/datasheets.rst; do not
   edit by hand.

.. list-table:: ARW against the thermomechanical floor at 300 K
   :header-rows: 1

   * - preset (+ configuration)
     - law
     - ARW (deg/√h)
     - floor (deg/√h)
     - efficiency
     - why none, or its caveat
   * - ``benchmark-identify``
     - adaptive
     - 0.6839
     - 0.1822
     - 0.07094
     - \ 
   * - \ 
     - sliding
     - 0.4784
     - 0.1822
     - 0.145
     - \ 
   * - \ 
     - composite
     - 0.3128
     - 0.1822
     - 0.3391
     - \ 
   * - ``fei2012-identify``
     - adaptive
     - 9.637
     - 3.169
     - 0.1082
     - \ 
   * - \ 
     - sliding
     - 9.977
     - 3.169
     - 0.1009
     - \ 
   * - \ 
     - composite
     - 6.046e+04
     - 3.172
     - 2.753e-09
     - measured by the Allan run, which starts on the reference with the true gains (K(0) = K\*) and holds; from power-on, the composite law's gains do not hold at the controller's sample time of 1.5 us (667 kHz, [controller] sample\_time = 0.0015): the turn-on run, over its first 100 time units, holds at 0.973 us (0.000973) and fails at 1.06 us; set [controller] sample\_time with a margin below 0.000973, or design gains that hold at 1.5 us
   * - ``fei2012-identify+controller_0p5us``
     - adaptive
     - 8.79
     - 3.169
     - 0.13
     - \ 
   * - \ 
     - sliding
     - 9.469
     - 3.169
     - 0.112
     - \ 
   * - \ 
     - composite
     - 15.22
     - 3.169
     - 0.04333
     - \
