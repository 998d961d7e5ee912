MODULE CELL3_MAIN
!  Sicherungskopie der Steuerung, Zelle 3 — Schleifstation
!  Stand: Inbetriebnahme, geprüft
  LOCAL CONST jointtarget jSafe{4} := [
    [[0,-10,20,0,60,0],[1200,9E+09,9E+09,9E+09,9E+09,9E+09]],
    [[-45,-5,15,0,65,-45],[1200,9E+09,9E+09,9E+09,9E+09,9E+09]],
    [[45,-5,15,0,65,45],[3399.99,9E+09,9E+09,9E+09,9E+09,9E+09]],
    [[90,0,10,0,70,90],[3399.99,9E+09,9E+09,9E+09,9E+09,9E+09]]];
  CONST jointtarget jGrind1 := [[12.3456,38.2101,-14.0999,2.0005,66.4012,-158.25],[2250.5,9E+09,9E+09,9E+09,9E+09,9E+09]];
  CONST jointtarget jGrind2 := [[18.75,41.1,-18.5,3.25,67.9,-152.0],[2250.5,9E+09,9E+09,9E+09,9E+09,9E+09]];
  CONST jointtarget jTrackOnly := [[0,0,0,0,0,0],[3400,9E+09,9E+09,9E+09,9E+09,9E+09]];
  VAR num nStation := 1;
  PERS num nCycles := 1873;

  PROC main()
    ! track to the grinding station first, robot axes untouched
    MoveExtJ jTrackOnly, vrot50, fine;
    MoveExtJ [[0,0,0,0,0,0],[2250.5,9E+09,9E+09,9E+09,9E+09,9E+09]], vlin200, fine;
    IF nStation = 1
      MoveAbsJ jSafe{1}\NoEOffs, v500, z50, tool0;
    TEST nStation
    CASE 1:
      MoveAbsJ jGrind1\NoEOffs, v100, fine, tGrind\WObj:=wGrinder;
      MoveAbsJ [[15.5,39.6,-16.3,2.6,67.15,-155.1],[2250.5,9E+09,9E+09,9E+09,9E+09,9E+09]]\NoEOffs, v50, fine, tGrind\WObj:=wGrinder;
      MoveAbsJ jGrind2\NoEOffs, v100, fine, tGrind\WObj:=wGrinder;
    CASE 2:
      MoveAbsJ jSafe{3}\NoEOffs, v500, z50, tool0;
    DEFAULT:
      ! MoveAbsJ jSafe{4}\NoEOffs, v500, z50, tool0;
      TPWrite "Station unbekannt: " \Num:=nStation;
    ENDTEST
    MoveAbsJ
      [[-45,-5,15,0,65,-45],
       [1200,9E+09,9E+09,9E+09,9E+09,9E+09]]\NoEOffs,
      v500, z50, tool0;
    nCycles := nCycles + 1;
  ENDPROC
ENDMODULE