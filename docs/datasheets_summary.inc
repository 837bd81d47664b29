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
     - 0.7285
     - 0.1822
     - 0.06255
     - \ 
   * - \ 
     - sliding
     - 0.4778
     - 0.1822
     - 0.1454
     - \ 
   * - \ 
     - composite
     - n/a
     - 0.1818
     - n/a
     - no -1/2 slope region: fewer than 3 consecutive taus with segment slopes within 0.2 of -1/2
   * - ``fei2012-identify``
     - adaptive
     - 11.41
     - 3.17
     - 0.07716
     - \ 
   * - \ 
     - sliding
     - 8.34
     - 3.17
     - 0.1444
     - \ 
   * - \ 
     - composite
     - 1862
     - 3.169
     - 2.897e-06
     - \
