.. Written by scripts/make_datasheet_page.py with docs/datasheets.rst; do not
   edit by hand.

.. list-table:: ARW against the thermomechanical floor at 300 K (quick plan)
   :header-rows: 1

   * - preset
     - law
     - ARW (deg/√h)
     - floor (deg/√h)
     - efficiency
     - why none
   * - ``benchmark-identify``
     - adaptive
     - 0.6562
     - 0.1822
     - 0.07711
     - \ 
   * - \ 
     - sliding
     - 0.4215
     - 0.1822
     - 0.1868
     - \ 
   * - \ 
     - composite
     - n/a
     - 0.1822
     - n/a
     - no -1/2 slope region: fewer than 3 consecutive taus with segment slopes within 0.2 of -1/2
   * - ``fei2012-identify``
     - adaptive
     - 11.32
     - 3.17
     - 0.07843
     - \ 
   * - \ 
     - sliding
     - 8.093
     - 3.17
     - 0.1534
     - \ 
   * - \ 
     - composite
     - 181.1
     - 3.17
     - 3.062e-04
     - \
