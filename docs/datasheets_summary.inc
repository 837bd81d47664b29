.. Written by scripts/make_datasheet_page.py with docs/datasheets.rst; do not
   edit by hand.

.. list-table:: ARW against the thermomechanical floor at 300 K
   :header-rows: 1

   * - preset
     - law
     - ARW (deg/√h)
     - floor (deg/√h)
     - efficiency
     - why none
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
     - \
